/*
 * Calibration routines with an exact, known instruction count (Thumb-2), used to turn the board counter into
 * instructions (QEMU icount) and to check that the count is exact (tools/wcet selftest):
 *   dp_cal_empty:      1 instruction  (bx lr)
 *   dp_cal_nop1000:    1001           (1000 nop, bx lr)
 *   dp_cal_nop2000:    2001
 *   dp_cal_loop(n):    2 n + 1 for n >= 1 (subs/bne per pass, bx lr)
 *   dp_cal_loop100:    203            (movs, b, then dp_cal_loop(100))
 *   dp_cal_mix:        124            (push, 2 movs, 10 x 12 [FPU convert/multiply/divide, load, store, test,
 *                                      an IT block with one skipped instruction, loop], pop)
 * The self-test (tools/wcet/qemu.py --selftest) checks that these counts come out exactly.
 */
    .syntax unified
    .thumb
    .text

    .global dp_cal_empty
    .type dp_cal_empty, %function
    .thumb_func
dp_cal_empty:
    bx lr
    .size dp_cal_empty, . - dp_cal_empty

    .global dp_cal_nop1000
    .type dp_cal_nop1000, %function
    .thumb_func
dp_cal_nop1000:
    .rept 1000
    nop
    .endr
    bx lr
    .size dp_cal_nop1000, . - dp_cal_nop1000

    .global dp_cal_nop2000
    .type dp_cal_nop2000, %function
    .thumb_func
dp_cal_nop2000:
    .rept 2000
    nop
    .endr
    bx lr
    .size dp_cal_nop2000, . - dp_cal_nop2000

    .global dp_cal_loop
    .type dp_cal_loop, %function
    .thumb_func
dp_cal_loop:
1:  subs r0, r0, #1
    bne 1b
    bx lr
    .size dp_cal_loop, . - dp_cal_loop

    .global dp_cal_loop100
    .type dp_cal_loop100, %function
    .thumb_func
dp_cal_loop100:
    movs r0, #100
    b dp_cal_loop
    .size dp_cal_loop100, . - dp_cal_loop100

    .global dp_cal_mix
    .type dp_cal_mix, %function
    .thumb_func
dp_cal_mix:
    push {r4, r5, lr}
    movs r4, #10
    movs r5, #0
2:  vmov s0, r4
    vcvt.f32.s32 s0, s0
    vmul.f32 s1, s0, s0
    vdiv.f32 s2, s1, s0
    ldr r0, [sp]
    str r0, [sp]
    tst r4, #1
    ite eq
    addeq r5, r5, #1
    subne r5, r5, #1
    subs r4, r4, #1
    bne 2b
    pop {r4, r5, pc}
    .size dp_cal_mix, . - dp_cal_mix

    .section .note.GNU-stack,"",%progbits
