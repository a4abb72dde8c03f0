/* ps_config.h: every platform choice of the Protoswarm VM, in one place (as Lua's luaconf.h).
 *
 * Each setting is guarded, so a port overrides it on the command line (-DPS_ALIGN=4) or in a
 * header included first, without editing this file.
 */
#ifndef PS_CONFIG_H
#define PS_CONFIG_H

#include <stdint.h>

/* PS_ALIGN: the alignment (a power of two) of the memory handed to ps_vm_init and
 * ps_scratch_init, and of every array the VM lays out inside it. */
#ifndef PS_ALIGN
#define PS_ALIGN 8u
#endif

/* PS_DEFAULT_BUDGET: a suggested instruction budget for one round (ps_vm_round takes any). */
#ifndef PS_DEFAULT_BUDGET
#define PS_DEFAULT_BUDGET 100000u
#endif

/* PS_VERIFY_MAX_PENDING: how many forward-jump targets the verifier can track at once (a fixed
 * table on the C stack; a program with more open targets at one point is refused). */
#ifndef PS_VERIFY_MAX_PENDING
#define PS_VERIFY_MAX_PENDING 64
#endif

/* PS_UNROLL: 1 compiles the field kernels that trade flash for speed: the hot folds (min-hood,
 * max-hood) unrolled into four partial folds that a superscalar CPU runs side by side, and the
 * key fold that reads two exports in place (FKEYNBR's, gradcast's step; without it FKEYNBR runs
 * as its parts). 0 keeps one short loop each. That is all it covers: the fused instructions
 * are PS_FUSE's. The results are the same bit for bit. The default is 1, except when the
 * compiler optimises for size (-Os, as on the SwarmBot), where the smaller code is worth more
 * than the speed. */
#ifndef PS_UNROLL
#ifdef __OPTIMIZE_SIZE__
#define PS_UNROLL 0
#else
#define PS_UNROLL 1
#endif
#endif

/* PS_FUSE: 1 runs each fused instruction of opcodes.def (FUSE) as one dispatch, with code of
 * its own; 0 runs it as its parts, one by one (its first part's code, then the rest as the
 * plain instructions they are), which is smaller. The budget is charged one per part either
 * way, so results, budget errors and their pcs are the same bit for bit. The default is 1, on
 * the SwarmBot too (about 300 bytes of Thumb: its gradient step is one pass over the exports);
 * a tracing build (PS_TRACE) is always 0, so the tracer sees every part. */
#ifdef PS_TRACE
#undef PS_FUSE
#define PS_FUSE 0
#endif
#ifndef PS_FUSE
#define PS_FUSE 1
#endif

/* PS_COMPUTED_GOTO: 1 dispatches through a table of label addresses (GCC's and clang's
 * labels-as-values, written with __extension__ so -std=c99 -pedantic builds stay quiet): each
 * instruction jumps to the next one's code itself, one indirect branch per instruction that
 * the CPU predicts apart. 0 is the switch in a loop, plain C99, for any other compiler. The
 * default is 1 under __GNUC__, except under -Os, where the table and the copies of the
 * dispatch cost flash. Same results bit for bit. */
#ifndef PS_COMPUTED_GOTO
#if defined(__GNUC__) && !defined(__OPTIMIZE_SIZE__)
#define PS_COMPUTED_GOTO 1
#else
#define PS_COMPUTED_GOTO 0
#endif
#endif

/* PS_NBR_INDEX: 1 lets a HAL give its neighbour table's exports as one array and an index per
 * neighbour (ps_nbr_table.export_index, hal.h) instead of a pointer per neighbour, so a host
 * that keeps every robot's export in one array (the simulator) need not write those pointers
 * every round. 0 leaves that code out (the HAL must give exports); the default is 1, except
 * under -Os, as PS_UNROLL. */
#ifndef PS_NBR_INDEX
#ifdef __OPTIMIZE_SIZE__
#define PS_NBR_INDEX 0
#else
#define PS_NBR_INDEX 1
#endif
#endif

/* PS_FN_INLINE: 1 expands each pointwise function of opcodes.def (FN1, FN2) wherever it is
 * applied: in its scalar opcode's case of the interpreter and in a loop of its own for VUN, VBIN,
 * FUN and FBIN. 0 keeps one copy of each, ps_fn1/ps_fn2 in pointwise.c, which the scalar opcodes
 * and those loops call for every value: about 1.6 KB less Thumb code on the SwarmBot for a call
 * more per value. The expressions are the same, so the results are the same bit for bit. The
 * default is 1, except under -Os, as PS_UNROLL. */
#ifndef PS_FN_INLINE
#ifdef __OPTIMIZE_SIZE__
#define PS_FN_INLINE 0
#else
#define PS_FN_INLINE 1
#endif
#endif

/* PS_TRACE: off by default. Define it to the name of a function with this signature and the VM
 * calls it before each instruction (e.g. -DPS_TRACE=my_trace, printing with ps_disasm):
 *     void my_trace(void *ctx, const ps_program *prog, uint32_t pc,
 *                   const float *stack, uint32_t depth);
 * ctx is the HAL context of the robot, stack the bottom of S, depth its current depth. */
#ifdef PS_TRACE
struct ps_program;
void PS_TRACE(void *ctx, const struct ps_program *prog, uint32_t pc, const float *stack,
              uint32_t depth);
#endif

/* PS_CHECKED: off by default. When defined, the interpreter also asserts its own invariants
 * (stack pointers inside their arrays, every slot operand inside its table) at run time: for
 * the fuzzing build and the sanitized tests, not for robots. */
#ifdef PS_CHECKED
#include <assert.h>
#define PS_ASSERT(c) assert(c)
#else
#define PS_ASSERT(c) ((void)0)
#endif

#endif
