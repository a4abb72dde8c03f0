/* disasm.c: one instruction as text, in the format of `psc disasm` (docs/bytecode.md
 * "Text form", without the pc): the name padded to 9, then the operands separated by spaces;
 * jump targets as @pc, function ids and fold kinds by their spellings. An instruction without
 * operands is just its name (no trailing blanks). No printf, so a small target can trace.
 */
#include "ps_internal.h"
#include "opcodes.h"

typedef struct out {
    char *buf;
    uint32_t size, n;         /* capacity, characters written (may exceed size - 1: cut) */
} out;

static void put_char(out *o, char c)
{
    if (o->n + 1 < o->size) o->buf[o->n] = c;
    o->n++;
}

static void put_str(out *o, const char *s)
{
    while (*s) put_char(o, *s++);
}

static void put_uint(out *o, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n) put_char(o, digits[--n]);
}

uint32_t ps_disasm(const ps_program *prog, uint32_t pc, char *buf, uint32_t size)
{
    out o;
    uint32_t op, len, at, next, part, n = 0, first = 1;
    const uint8_t *tmpl;
    const char *kinds;

    if (!prog || pc >= prog->code_len) return 0;
    op = prog->code[pc];
    if (op >= PS_OP_COUNT) return 0;
    len = ps_op_size(op);
    if (len > prog->code_len - pc) return 0;
    next = pc + len;

    o.buf = buf;
    o.size = buf ? size : 0;
    o.n = 0;
    put_str(&o, ps_op_name(op));
    tmpl = ps_fuse_template(op, &n);
    for (part = pc; part < next; part += ps_op_size(op)) {   /* each part; one for most */
        if (tmpl) op = tmpl[part - pc];   /* the part's opcode, as the template has it */
        for (kinds = ps_op_operands(op), at = part + 1; *kinds; at += ps_operand_size(*kinds), kinds++) {
            const uint8_t *p = prog->code + at;
            if (tmpl && tmpl[at - pc] != PS_FUSE_ANY) continue;
            if (first) do put_char(&o, ' '); while (o.n < 9);   /* a name of 9 or more letters: one space */
            else put_char(&o, ' ');
            first = 0;
            switch (*kinds) {
            case 'c':
                if (p[0] >= 128u) {
                    put_char(&o, '-');
                    put_uint(&o, 256u - p[0]);
                } else {
                    put_uint(&o, p[0]);
                }
                break;
            case 'j': put_char(&o, '@'); put_uint(&o, next + ps_rd16(p)); break;
            case 'f':
                if (ps_fn_arity(p[0])) put_str(&o, ps_fn_spelling(p[0]));
                else put_uint(&o, p[0]);
                break;
            case 'k':
                if (p[0] < PS_HOOD_COUNT) put_str(&o, ps_hood_spelling(p[0]));
                else put_uint(&o, p[0]);
                break;
            default: put_uint(&o, p[0]); break;
            }
        }
    }
    if (o.size) o.buf[o.n < o.size ? o.n : o.size - 1] = '\0';
    return next;
}
