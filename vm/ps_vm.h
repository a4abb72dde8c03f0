/* ps_vm.h: the public API of the Protoswarm virtual machine.
 *
 * The host owns all memory, as with lua_newstate: it loads (and so verifies) a program once,
 * asks how many bytes one robot's state and one thread's scratch need, hands those bytes over,
 * and steps each robot one round at a time with an instruction budget. The VM never calls
 * malloc and keeps no globals, so one process can host a million robots on many threads.
 *
 *   ps_program prog;  ps_error err;
 *   if (ps_program_load(&prog, bytes, len, &err) != PS_OK) report(err.message, err.offset);
 *   ps_vm *vm = ps_vm_init(state_mem, ps_vm_size(&prog), &prog, robot_id, seed);
 *   ps_scratch *s = ps_scratch_init(scratch_mem, ps_scratch_size(&prog, 32), &prog, 32);
 *   for (;;) ps_vm_round(vm, s, &hal, hal_ctx, PS_DEFAULT_BUDGET);
 *
 * A robot's state (ps_vm) persists between rounds; scratch (stacks) is needed only during a
 * round and may be shared by every robot stepped on one thread.
 */
#ifndef PS_VM_H
#define PS_VM_H

#include <stdint.h>
#include "ps_config.h"
#include "../hal/hal.h"

#define PS_MAGIC0 0x50u          /* 'P' */
#define PS_MAGIC1 0x53u          /* 'S' */
#define PS_FORMAT_VERSION 4u
#define PS_FLAG_DEBUG 0x01u      /* a debug section follows the body */
#define PS_FLAG_PROCS 0x02u      /* the header has a 13th size, nproc, and the body a process table */

typedef enum ps_status {
    PS_OK = 0,
    /* loading and verifying */
    PS_ERR_TRUNCATED,     /* the bytes end before the header or a section says they do */
    PS_ERR_MAGIC,         /* not Protoswarm bytecode */
    PS_ERR_VERSION,       /* a format version this VM does not run */
    PS_ERR_HASH,          /* the body does not match the program hash: corrupt */
    PS_ERR_HEADER,        /* a size in the header is out of range */
    PS_ERR_OPCODE,        /* an unknown opcode */
    PS_ERR_OPERAND,       /* an operand out of range (slot, constant, function, width) */
    PS_ERR_JUMP,          /* a jump that is not forward onto an instruction of its function */
    PS_ERR_STACK,         /* stack depth underflows, overflows the declared maximum, or differs where paths meet */
    PS_ERR_FIELD,         /* a field instruction outside a field section, or the reverse */
    PS_ERR_END,           /* a function can run off its end */
    /* running */
    PS_ERR_BUDGET,        /* the round used its instruction budget */
    PS_ERR_DEPTH,         /* recursion deeper than the program's declared call depth */
    PS_ERR_MEMORY,        /* memory given to ps_vm_init/ps_scratch_init too small or misaligned */
    PS_ERR_PACKET,        /* a radio packet that is malformed, corrupt or for another program */
    PS_STATUS_COUNT
} ps_status;

const char *ps_status_name(ps_status status);

typedef struct ps_error {
    ps_status status;
    uint32_t offset;          /* byte offset in the bytecode (or code pc) where it was found */
    const char *message;      /* static text, never NULL after a failed load */
} ps_error;

/* A loaded, verified program. It points into the caller's bytes, which must outlive it. */
typedef struct ps_program {
    const uint8_t *code;      /* code_len bytes; main starts at 0 */
    const uint8_t *consts;    /* nconst little-endian float32s */
    const uint8_t *funcs;     /* nfunc entries of 4 u16 LE: offset, nargs, nret, max_stack */
    const uint8_t *mirrors;   /* nmirror pairs of u8: export slot, state slot (see below) */
    const uint8_t *procs;     /* nproc entries of 6 u8: capacity, export, export stride, flags,
                               * state, state stride (docs/bytecode.md "Processes") */
    const uint8_t *debug;     /* debug section payload, or NULL */
    uint32_t code_len, nconst, nfunc, debug_len;
    uint32_t hash;
    uint32_t nstate;          /* rep state slots (float32 each) */
    uint32_t nexport;         /* export slots; the first ndomain are domain flags */
    uint32_t ndomain;
    uint32_t out_width;       /* scalars in the program's output */
    uint32_t max_stack;       /* S depth main needs (functions declare their own) */
    uint32_t max_fstack;      /* F depth of the deepest field section */
    uint32_t max_depth;       /* call depth allowed for recursive functions */
    uint32_t nprobe;
    uint32_t nmirror;         /* exports that send a rep's state as it is at the end of the round */
    uint32_t nproc;           /* spawn forms: tables of keyed process instances */
    uint32_t flags;
} ps_program;

/* Decode the header, check the hash and verify every instruction. Nothing runs otherwise. */
ps_status ps_program_load(ps_program *prog, const uint8_t *bytes, uint32_t len, ps_error *err);

/* One robot. Opaque: use the functions below. */
typedef struct ps_vm ps_vm;
/* One thread's working memory for rounds. Opaque. */
typedef struct ps_scratch ps_scratch;

/* Bytes of state one robot running prog needs (including the ps_vm itself). */
uint32_t ps_vm_size(const ps_program *prog);
/* Lay a robot out in mem (aligned to PS_ALIGN, size >= ps_vm_size) and return mem itself, so
 * a host may keep robots at a fixed stride. NULL if it does not fit. */
ps_vm *ps_vm_init(void *mem, uint32_t size, const ps_program *prog, uint32_t id, uint32_t seed);

/* Bytes of scratch for rounds with up to nbr_capacity neighbours (more are ignored). */
uint32_t ps_scratch_size(const ps_program *prog, uint32_t nbr_capacity);
ps_scratch *ps_scratch_init(void *mem, uint32_t size, const ps_program *prog, uint32_t nbr_capacity);

/* Run one round: read the clock and the neighbour table, evaluate the program, update the
 * output, send the export. On an error the round stops where it is: the output and the export
 * keep their previous values, nothing is sent, and the status and pc are kept for the host. */
ps_status ps_vm_round(ps_vm *vm, ps_scratch *scratch, const ps_hal *hal, void *ctx, uint32_t budget);

const float *ps_vm_output(const ps_vm *vm);     /* prog->out_width scalars */
const float *ps_vm_exports(const ps_vm *vm);    /* prog->nexport scalars */
uint32_t ps_vm_rounds(const ps_vm *vm);         /* rounds completed */
ps_status ps_vm_status(const ps_vm *vm, uint32_t *pc);  /* of the latest round */
uint32_t ps_vm_used(const ps_vm *vm);           /* instructions the latest round executed */
uint32_t ps_vm_drops(const ps_vm *vm);          /* processes refused for want of room, all rounds */

/* Disassemble the instruction at pc into buf (the format of `psc disasm`, without the pc).
 * Returns the pc of the next instruction, or 0 if pc is not a valid instruction. */
uint32_t ps_disasm(const ps_program *prog, uint32_t pc, char *buf, uint32_t size);

/* Radio packets: one robot's export, tagged with the program hash, sealed by a CRC-16.
 *   0 u8 0xA5   1 u32 hash   5 u32 sender id   9 u16 sequence   11 u16 n   13 n x f32   crc16
 * All little-endian. Decoding refuses anything malformed, corrupt or for another program. */
#define PS_PACKET_OVERHEAD 15u
uint32_t ps_packet_size(const ps_program *prog);
uint32_t ps_packet_encode(const ps_program *prog, uint32_t sender, uint16_t seq,
                          const float *exports, uint8_t *out, uint32_t cap);
ps_status ps_packet_decode(const ps_program *prog, const uint8_t *packet, uint32_t len,
                           uint32_t *sender, uint16_t *seq, float *exports_out);

#endif
