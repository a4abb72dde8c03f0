/* program.c: loading a .psb container (docs/bytecode.md "Layout"): header, sizes, hash and
 * function table; then the verifier checks the code. Also the names of the statuses.
 */
#include <string.h>

#include "ps_internal.h"

#define PS_HEADER_FIELDS 13u      /* the 13th, nproc, only with PS_FLAG_PROCS */
#define PS_VARINT_BYTES 3u

/* Upper bounds of the header sizes (one-byte operands, u16 function entries). */
#define PS_MAX_SLOTS 256u         /* constants, state slots, export slots, functions, probes */
#define PS_MAX_DEPTHS 0xFFFFu     /* max_stack, max_fstack, max_depth */

static ps_status refuse(ps_program *prog, ps_error *err, ps_status st, uint32_t offset,
                        const char *message)
{
    memset(prog, 0, sizeof *prog);
    if (err) {
        err->status = st;
        err->offset = offset;
        err->message = message;
    }
    return st;
}

static uint32_t fnv1a(const uint8_t *p, uint32_t n)
{
    uint32_t h = 0x811C9DC5u;
    uint32_t i;
    for (i = 0; i < n; i++) h = (h ^ p[i]) * 0x01000193u;
    return h;
}

ps_status ps_program_load(ps_program *prog, const uint8_t *bytes, uint32_t len, ps_error *err)
{
    uint32_t v[PS_HEADER_FIELDS] = {0}, at[PS_HEADER_FIELDS] = {0};
    uint32_t pos = 8, i, end, flags, nfields;
    ps_error scratch_err;
    ps_status st;

    if (!err) err = &scratch_err;
    if (!prog) return PS_ERR_MEMORY;
    if (!bytes || len < 8) return refuse(prog, err, PS_ERR_TRUNCATED, len, "shorter than the 8-byte header");
    if (bytes[0] != PS_MAGIC0 || bytes[1] != PS_MAGIC1)
        return refuse(prog, err, PS_ERR_MAGIC, 0, "not Protoswarm bytecode (bad magic)");
    if (bytes[2] != PS_FORMAT_VERSION)
        return refuse(prog, err, PS_ERR_VERSION, 2, "a format version this VM does not run");
    flags = bytes[3];
    if (flags & ~(PS_FLAG_DEBUG | PS_FLAG_PROCS)) return refuse(prog, err, PS_ERR_HEADER, 3, "unknown flag bits");
    nfields = flags & PS_FLAG_PROCS ? PS_HEADER_FIELDS : PS_HEADER_FIELDS - 1u;

    /* code_len nconst nstate nexport ndomain out_width max_stack max_fstack nfunc max_depth nprobe nmirror
     * nproc */
    for (i = 0; i < nfields; i++) {
        uint32_t n = 0, k;
        at[i] = pos;
        for (k = 0;; k++) {
            uint32_t b;
            if (pos >= len) return refuse(prog, err, PS_ERR_TRUNCATED, pos, "the bytes end inside the header");
            b = bytes[pos++];
            n |= (b & 0x7Fu) << (7u * k);
            if (!(b & 0x80u)) break;
            if (k + 1 == PS_VARINT_BYTES)
                return refuse(prog, err, PS_ERR_HEADER, at[i], "a header size longer than 3 bytes");
        }
        v[i] = n;
    }
    /* each is < 2^21, so this cannot overflow */
    end = pos + v[0] + 4u * v[1] + 8u * v[8] + 2u * v[11] + 6u * v[12];
    if (end > len) return refuse(prog, err, PS_ERR_TRUNCATED, len, "the bytes end before the body does");
    if (!(flags & PS_FLAG_DEBUG) && end != len)
        return refuse(prog, err, PS_ERR_HEADER, end, "bytes after the body and no debug flag");
    if (fnv1a(bytes + 8, end - 8) != ps_rd32(bytes + 4))
        return refuse(prog, err, PS_ERR_HASH, 4, "the body does not match the program hash");

    if (v[1] > PS_MAX_SLOTS) return refuse(prog, err, PS_ERR_HEADER, at[1], "more than 256 constants");
    if (v[2] > PS_MAX_SLOTS) return refuse(prog, err, PS_ERR_HEADER, at[2], "more than 256 state slots");
    if (v[3] > PS_MAX_SLOTS) return refuse(prog, err, PS_ERR_HEADER, at[3], "more than 256 export slots");
    if (v[4] > v[3]) return refuse(prog, err, PS_ERR_HEADER, at[4], "more domain flags than export slots");
    if (v[6] > PS_MAX_DEPTHS) return refuse(prog, err, PS_ERR_HEADER, at[6], "max_stack above 65535");
    if (v[5] > v[6]) return refuse(prog, err, PS_ERR_HEADER, at[5], "out_width above max_stack");
    if (v[7] > PS_MAX_DEPTHS) return refuse(prog, err, PS_ERR_HEADER, at[7], "max_fstack above 65535");
    if (v[8] > PS_MAX_SLOTS) return refuse(prog, err, PS_ERR_HEADER, at[8], "more than 256 functions");
    if (v[9] > PS_MAX_DEPTHS) return refuse(prog, err, PS_ERR_HEADER, at[9], "max_depth above 65535");
    if (v[10] > PS_MAX_SLOTS) return refuse(prog, err, PS_ERR_HEADER, at[10], "more than 256 probes");
    if (v[11] > v[3]) return refuse(prog, err, PS_ERR_HEADER, at[11], "more mirrors than export slots");
    if (v[12] > PS_MAX_SLOTS) return refuse(prog, err, PS_ERR_HEADER, at[12], "more than 256 processes");

    prog->code = bytes + pos;
    prog->code_len = v[0];
    prog->consts = prog->code + v[0];
    prog->nconst = v[1];
    prog->funcs = prog->consts + 4u * v[1];
    prog->nfunc = v[8];
    prog->mirrors = prog->funcs + 8u * v[8];
    prog->nmirror = v[11];
    prog->procs = prog->mirrors + 2u * v[11];
    prog->nproc = v[12];
    prog->debug = (flags & PS_FLAG_DEBUG) ? bytes + end : NULL;
    prog->debug_len = (flags & PS_FLAG_DEBUG) ? len - end : 0;
    prog->hash = ps_rd32(bytes + 4);
    prog->nstate = v[2];
    prog->nexport = v[3];
    prog->ndomain = v[4];
    prog->out_width = v[5];
    prog->max_stack = v[6];
    prog->max_fstack = v[7];
    prog->max_depth = v[9];
    prog->nprobe = v[10];
    prog->flags = flags;

    /* the function table: code regions ascending after main's, each able to hold its frame */
    for (i = 0; i < prog->nfunc; i++) {
        uint32_t off = PS_FN_OFFSET(prog, i), entry = (uint32_t)(prog->funcs - bytes) + 8u * i;
        uint32_t lo = i ? PS_FN_OFFSET(prog, i - 1) + 1u : 1u;
        if (off < lo || off >= prog->code_len)
            return refuse(prog, err, PS_ERR_HEADER, entry, "function offsets must ascend inside the code, after main");
        if (PS_FN_NARGS(prog, i) > PS_FN_MAXSTACK(prog, i) || PS_FN_NRET(prog, i) > PS_FN_MAXSTACK(prog, i))
            return refuse(prog, err, PS_ERR_HEADER, entry, "a function's nargs or nret exceeds its max_stack");
    }

    /* mirrors: a state slot copied into a value export slot when a round completes */
    for (i = 0; i < prog->nmirror; i++) {
        uint32_t e = prog->mirrors[2u * i], s = prog->mirrors[2u * i + 1u];
        uint32_t entry = (uint32_t)(prog->mirrors - bytes) + 2u * i;
        if (e < prog->ndomain || e >= prog->nexport || s >= prog->nstate)
            return refuse(prog, err, PS_ERR_OPERAND, entry, "a mirror names an export or state slot out of range");
    }

    /* processes: each instance's export block (key, status, flags, ...) and state slots inside
     * the program's, after the domain flags */
    for (i = 0; i < prog->nproc; i++) {
        uint32_t cap = PS_PROC_CAP(prog, i), es = PS_PROC_ESTRIDE(prog, i), ss = PS_PROC_SSTRIDE(prog, i);
        uint32_t entry = (uint32_t)(prog->procs - bytes) + 6u * i;
        if (cap == 0 || es < 2u + PS_PROC_NFLAG(prog, i) || PS_PROC_EXPORT(prog, i) < prog->ndomain ||
            PS_PROC_EXPORT(prog, i) + cap * es > prog->nexport || PS_PROC_STATE(prog, i) + cap * ss > prog->nstate)
            return refuse(prog, err, PS_ERR_OPERAND, entry, "a process table entry out of range");
    }

    st = ps_verify(prog, err);
    if (st != PS_OK) {
        ps_error keep = *err;
        refuse(prog, err, st, keep.offset, keep.message);
    }
    return st;
}

const char *ps_status_name(ps_status status)
{
    static const char *const names[PS_STATUS_COUNT] = {
        "PS_OK", "PS_ERR_TRUNCATED", "PS_ERR_MAGIC", "PS_ERR_VERSION", "PS_ERR_HASH",
        "PS_ERR_HEADER", "PS_ERR_OPCODE", "PS_ERR_OPERAND", "PS_ERR_JUMP", "PS_ERR_STACK",
        "PS_ERR_FIELD", "PS_ERR_END", "PS_ERR_BUDGET", "PS_ERR_DEPTH", "PS_ERR_MEMORY",
        "PS_ERR_PACKET"
    };
    return (unsigned)status < PS_STATUS_COUNT ? names[status] : "PS_ERR_UNKNOWN";
}
