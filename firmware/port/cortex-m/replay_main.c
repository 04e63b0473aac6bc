/**
 * @file replay_main.c
 * @brief The Cortex-M replay: runs the real dp_ctrl_step over recorded inputs and writes, for every step, the
 *        outputs (conformance with the host float32 build) and its cost (board counter ticks, stack high-water
 *        mark, per-module phase costs). Host I/O through semihosting; nothing of it is inside a measured region.
 *
 *   command line (semihosting):  replay IN.hfrec OUT.hfrpl
 *
 * IN is a recording (sil/holdfast_sil/record.py documents the format): a header, optionally the raw float32
 * dp_ctrl_cfg_t (tools/wcet checks that its layout is the same on host and target), then fixed-size records
 * of kind INIT (dp_ctrl_init with the header's configuration), RESET (dp_ctrl_reset with the record's inputs),
 * STEP (dp_ctrl_step), PROBE (a STEP followed by the allocator bound probe) or SYNC (the host's controller state
 * words follow the record and are loaded before the step: the conformance check steps from the host's state). OUT is the replay file that
 * tools/wcet/replay.py reads (format below, all little-endian 32-bit words).
 *
 * Per STEP the real step runs once on the real state, measured around the call with the stack painted below
 * the current stack pointer. The phases are then measured on a copy of the state taken before the step, by the
 * same dp_ctrl_step compiled a second time with its DP_PHASE_MARK hooks on (dp_ctrl_step_phased, built from
 * firmware/core/dp_ctrl.c by mk/cross.mk with -DDP_PHASE_MARK_FN=dp_phase_mark): no copy of the step's code
 * lives here, and the measured step itself is the production object, mark-free. The copy is discarded. PROBE adds, on another copy, the allocator's QP (dp_alloc_build_qp)
 * solved by dp_qp_solve with max_iter = 1 .. DP_REPLAY_PROBE_ITERS from the same warm start: the cost
 * of each additional iteration, which bounds the allocator by construction (docs/wcet.md).
 *
 * Exit status: 0 success; 2 command line; 3 input file; 4 bad recording header; 5 configuration size
 * mismatch; 6 dp_ctrl_init refused the configuration; 7 truncated record; 8 output file; 9 unknown record;
 * 10 state word count differs from this build's.
 */
#include <string.h>

#include "dp_board.h"
#include "dp_cal.h"
#include "dp_ctrl.h"
#include "dp_math.h"
#include "dp_phase.h"
#include "dp_replay_state.h"
#include "dp_semihost.h"

/* ---- file formats -------------------------------------------------------------------------------------------- */

#define REC_MAGIC "HFREC1\r\n"
#define RPL_MAGIC "HFRPL1\r\n"
#define REC_VERSION 2u
#define RPL_VERSION 2u
#define REC_HDR_BYTES 32u

enum { REC_STEP = 1, REC_RESET = 2, REC_INIT = 3, REC_PROBE = 4, REC_SYNC = 5 };

/** Most state words a SYNC record may carry. */
#define STATE_WORDS_MAX 512u

/** Phases: the intervals between dp_ctrl_step's DP_PHASE_MARK hooks (dp_phase.h), in replay file order. */
#define N_PH ((uint32_t)DP_PHASE_END)
DP_STATIC_ASSERT(DP_PHASE_END == 5, replay_phase_count);

/** dp_ctrl_step with the phase marks on (the same source, compiled by mk/cross.mk as dp_ctrl_phased.o). */
dp_status_t dp_ctrl_step_phased(dp_ctrl_t *self, const dp_ctrl_in_t *in, dp_ctrl_out_t *out);

/** Iterations probed per PROBE record (the configured cap is at most DP_ALLOC_ITER_MAX). */
#define DP_REPLAY_PROBE_ITERS DP_ALLOC_ITER_MAX

/** Stack bytes painted below the stack pointer before each measured step. */
#define PAINT_BYTES 6144u
#define PAINT_WORD 0xA5C3A5C3u

/* Record: kind, 15 setpoint/nav reals, f_fb[n], alpha_fb[n], avail_mask, meas_flags, pos_lag_s, hdg_lag_s, then
 * the recorded outputs (sil/holdfast_sil/record.py, version 2). */
#define REC_IN_WORDS(n) (20u + 2u * (n))
#define REC_OUT_WORDS(n) (3u + 2u * (n) + 12u)
#define REC_WORDS(n) (REC_IN_WORDS(n) + REC_OUT_WORDS(n))
/* Replay record: kind, status, flags, alloc_iter, outputs (2n + 12), step ticks, stack bytes, N_PH phases. */
#define RPL_WORDS(n) (4u + 2u * (n) + 12u + 2u + (uint32_t)N_PH)
#define RPL_PROBE_WORDS (2u + 2u * (uint32_t)DP_REPLAY_PROBE_ITERS)

/* ---- state (static: nothing is allocated) --------------------------------------------------------------------- */

extern uint32_t _sstack;

static dp_ctrl_cfg_t g_cfg;
static dp_ctrl_t g_ctrl;
static dp_ctrl_t g_scratch;
static dp_ctrl_out_t g_scratch_out;
static uint32_t g_marks[DP_PHASE_END + 1];
static uint32_t g_mark_cost; /* ticks one mark adds to the interval it ends (calibrated once) */
static uint8_t g_marked[DP_PHASE_END + 1];
static dp_ctrl_t g_before;
static dp_alloc_t g_alloc_probe;
static dp_ctrl_in_t g_in;
static dp_ctrl_out_t g_out;
static uint32_t g_rec[REC_WORDS(DP_N_THR_MAX)];
static uint32_t g_rpl[RPL_WORDS(DP_N_THR_MAX) + RPL_PROBE_WORDS];
static uint8_t g_obuf[8192];
static uint32_t g_obuf_len;
static int32_t g_ofd = -1;
static char g_cmdline[256];
static uint32_t g_state[STATE_WORDS_MAX];

/* ---- small helpers ------------------------------------------------------------------------------------------- */

static void fail(int32_t code, const char *msg)
{
    dp_sh_puts("replay: ");
    dp_sh_puts(msg);
    dp_sh_puts("\n");
    dp_board_halt(code);
}

static void out_flush(void)
{
    if ((g_obuf_len > 0u) && (dp_sh_write(g_ofd, g_obuf, g_obuf_len) != 0)) {
        fail(8, "cannot write the output file");
    }
    g_obuf_len = 0u;
}

static void out_words(const uint32_t *w, uint32_t n)
{
    const uint32_t bytes = 4u * n;
    if (g_obuf_len + bytes > sizeof(g_obuf)) {
        out_flush();
    }
    memcpy(&g_obuf[g_obuf_len], w, bytes);
    g_obuf_len += bytes;
}

static int read_exact(int32_t fd, void *buf, uint32_t len)
{
    uint8_t *p = (uint8_t *)buf;
    uint32_t got = 0u;
    while (got < len) {
        const int32_t r = dp_sh_read(fd, &p[got], len - got);
        if (r <= 0) {
            return (got == 0u) ? 0 : -1;
        }
        got += (uint32_t)r;
    }
    return 1;
}

static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint16_t rd_u16(const uint8_t *p)
{
    return (uint16_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8));
}

static dp_real_t word_real(uint32_t w)
{
    float f;
    memcpy(&f, &w, sizeof(f));
    return (dp_real_t)f;
}

static uint32_t real_word(dp_real_t x)
{
    const float f = (float)x;
    uint32_t w;
    memcpy(&w, &f, sizeof(w));
    return w;
}

/** Split the command line "replay IN OUT" in place; returns the number of words (at most 3). */
static int split_cmdline(char *s, char *words[3])
{
    int n = 0;
    while ((*s != '\0') && (n < 3)) {
        while (*s == ' ') {
            s++;
        }
        if (*s == '\0') {
            break;
        }
        words[n++] = s;
        while ((*s != ' ') && (*s != '\0')) {
            s++;
        }
        if (*s == ' ') {
            *s++ = '\0';
        }
    }
    return n;
}

static void decode_inputs(const uint32_t *w, uint32_t n, dp_ctrl_in_t *in)
{
    uint32_t i;
    memset(in, 0, sizeof(*in));
    for (i = 0u; i < 3u; ++i) {
        in->eta[i] = word_real(w[1u + i]);
        in->nu[i] = word_real(w[4u + i]);
        in->eta_d[i] = word_real(w[7u + i]);
        in->eta_d_dot[i] = word_real(w[10u + i]);
        in->eta_d_ddot[i] = word_real(w[13u + i]);
    }
    for (i = 0u; i < n; ++i) {
        in->f_fb_N[i] = word_real(w[16u + i]);
        in->alpha_fb_rad[i] = word_real(w[16u + n + i]);
    }
    in->avail_mask = w[16u + 2u * n];
    in->meas_flags = w[17u + 2u * n];
    in->pos_lag_s = word_real(w[18u + 2u * n]);
    in->hdg_lag_s = word_real(w[19u + 2u * n]);
}

/* ---- measurement --------------------------------------------------------------------------------------------- */

static uint32_t read_sp(void)
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

/**
 * The real step, measured: the PAINT_BYTES below the stack pointer are painted, the counter is read around the
 * call, and the deepest overwritten word gives the stack the step used (its own frames and every library call).
 * Not inlined, so that the stack pointer read here is the one the call starts from.
 */
static __attribute__((noinline)) uint32_t measured_step(dp_status_t *st, uint32_t *stack_bytes)
{
    uint32_t *lo;
    uint32_t *p;
    uint32_t t0;
    uint32_t t1;
    const uint32_t sp = read_sp();

    lo = (uint32_t *)(uintptr_t)(sp - PAINT_BYTES);
    if (lo < &_sstack) {
        lo = &_sstack;
    }
    for (p = lo; p < (uint32_t *)(uintptr_t)sp; ++p) {
        *(volatile uint32_t *)p = PAINT_WORD;
    }
    t0 = dp_board_count();
    *st = dp_ctrl_step(&g_ctrl, &g_in, &g_out);
    t1 = dp_board_count();
    for (p = lo; (p < (uint32_t *)(uintptr_t)sp) && (*(volatile uint32_t *)p == PAINT_WORD); ++p) {
    }
    *stack_bytes = sp - (uint32_t)(uintptr_t)p;
    return dp_board_elapsed(t0, t1);
}

#define MEASURE(dst, call)                                                                                       \
    do {                                                                                                         \
        uint32_t t0_ = dp_board_count();                                                                          \
        call;                                                                                                    \
        (dst) = dp_board_elapsed(t0_, dp_board_count());                                                         \
    } while (0)

/** The phase recorder of dp_ctrl_step_phased (its DP_PHASE_MARK_FN): the board counter at each mark. */
void dp_phase_mark(int id);
void dp_phase_mark(int id)
{
    if ((id >= 0) && (id <= (int)DP_PHASE_END)) {
        g_marks[id] = dp_board_count();
        g_marked[id] = 1u;
    }
}

/*
 * Cost of one mark as seen by a phase: two marks back to back; their interval is one counter read plus the call.
 * Subtracted from every phase, so that the phases measure dp_ctrl_step's own work (they then add up to the step
 * minus its entry, argument checks and exit).
 */
static void calibrate_marks(void)
{
    dp_phase_mark(0);
    dp_phase_mark(1);
    g_mark_cost = dp_board_elapsed(g_marks[0], g_marks[1]);
}

/**
 * Phases of this step on g_scratch (a copy of the state before the step): dp_ctrl_step_phased on the same inputs,
 * ph[k] = counter ticks from mark k to mark k + 1. A phase whose marks were not both reached (a rejected input
 * returns after the validation mark) is 0.
 */
static void measure_phases(const dp_ctrl_in_t *in, uint32_t ph[N_PH])
{
    uint32_t k;
    memset(g_marked, 0, sizeof(g_marked));
    (void)dp_ctrl_step_phased(&g_scratch, in, &g_scratch_out);
    for (k = 0u; k < N_PH; ++k) {
        uint32_t d = 0u;
        if ((g_marked[k] != 0u) && (g_marked[k + 1u] != 0u)) {
            d = dp_board_elapsed(g_marks[k], g_marks[k + 1u]);
            d = (d > g_mark_cost) ? (d - g_mark_cost) : 0u;
        }
        ph[k] = d;
    }
}

/**
 * Allocator bound probe on the state before the step: the QP of
 * this step solved with max_iter = 1, 2, ... from the same warm start. Writes the iterations used and the
 * counter ticks of each solve; stops after the first solve that converged before its cap.
 */
static void probe_alloc(const dp_ctrl_t *before, const dp_vec3_t tau_c, uint32_t mask, uint32_t *w)
{
    static dp_real_t z[DP_QP_N_MAX];
    static int8_t ws[DP_QP_N_MAX];
    uint16_t m;
    uint16_t used = 0;
    dp_qp_result_t res;
    uint32_t n_done = 0u;

    memset(w, 0, sizeof(uint32_t) * RPL_PROBE_WORDS);
    g_alloc_probe = before->alloc;
    (void)dp_alloc_build_qp(&g_alloc_probe, tau_c, mask);
    for (m = 1u; m <= DP_REPLAY_PROBE_ITERS; ++m) {
        uint32_t ticks;
        memcpy(z, g_alloc_probe.z_prev, sizeof(z));
        memcpy(ws, g_alloc_probe.ws, sizeof(ws));
        MEASURE(ticks, (void)dp_qp_solve(&g_alloc_probe.qp.box, m, z, ws, &res, &g_alloc_probe.work));
        used = res.iterations;
        w[2u + 2u * n_done] = used;
        w[3u + 2u * n_done] = ticks;
        n_done++;
        if (used < m) {
            break;
        }
    }
    w[0] = n_done;
    w[1] = g_alloc_probe.qp.box.n;
}

/* ---- main ---------------------------------------------------------------------------------------------------- */

int main(void)
{
    char *argv[3];
    uint8_t hdr[REC_HDR_BYTES];
    uint32_t cfg_len;
    uint32_t state_words;
    uint32_t rec_bytes;
    uint32_t n;
    int32_t ifd;
    dp_cal_t cal;
    uint32_t hw[16];
    uint32_t n_rec = 0u;
    int have_init = 0;

    dp_board_init();
    if ((dp_sh_cmdline(g_cmdline, sizeof(g_cmdline) - 1u) < 0) || (split_cmdline(g_cmdline, argv) != 3)) {
        fail(2, "usage: replay IN.hfrec OUT.hfrpl");
    }
    ifd = dp_sh_open(argv[1], DP_SH_MODE_RB);
    if (ifd < 0) {
        fail(3, "cannot open the recording");
    }
    if ((read_exact(ifd, hdr, REC_HDR_BYTES) != 1) || (memcmp(hdr, REC_MAGIC, 8u) != 0) ||
        (rd_u16(&hdr[8]) != REC_VERSION) || (rd_u16(&hdr[12]) != 4u)) {
        fail(4, "not a version-2 float32 recording");
    }
    n = rd_u16(&hdr[10]);
    cfg_len = rd_u32(&hdr[16]);
    rec_bytes = rd_u32(&hdr[20]);
    state_words = rd_u32(&hdr[24]);
    if ((n < 1u) || (n > DP_N_THR_MAX) || (rec_bytes != 4u * REC_WORDS(n))) {
        fail(4, "recording: n_thr or record size out of range");
    }
    if ((state_words != 0u) && ((state_words != dp_replay_state_words) || (state_words > STATE_WORDS_MAX))) {
        fail(10, "recording: state word count differs from this build's dp_ctrl_t");
    }
    if (cfg_len == 0u) {
        dp_ctrl_default_cfg(&g_cfg);
    } else if (cfg_len != (uint32_t)sizeof(dp_ctrl_cfg_t)) {
        fail(5, "recording: configuration size differs from this build's dp_ctrl_cfg_t");
    } else if (read_exact(ifd, &g_cfg, cfg_len) != 1) {
        fail(4, "recording: truncated configuration");
    }

    g_ofd = dp_sh_open(argv[2], DP_SH_MODE_WB);
    if (g_ofd < 0) {
        fail(8, "cannot open the output file");
    }
    dp_cal_run(&cal);
    calibrate_marks();
    memset(hw, 0, sizeof(hw));
    memcpy(hw, RPL_MAGIC, 8u);
    hw[2] = RPL_VERSION;
    hw[3] = n;
    hw[4] = (uint32_t)dp_board_counter_kind();
    hw[5] = dp_board_counter_hz();
    hw[6] = cal.empty;
    hw[7] = cal.nop1000;
    hw[8] = cal.nop2000;
    hw[9] = (uint32_t)sizeof(dp_ctrl_t);
    hw[10] = RPL_WORDS(n);
    hw[11] = RPL_PROBE_WORDS;
    hw[12] = (uint32_t)N_PH;
    hw[13] = PAINT_BYTES;
    hw[14] = (uint32_t)DP_REPLAY_PROBE_ITERS;
    hw[15] = g_mark_cost;
    out_words(hw, 16u);

    for (;;) {
        const int r = read_exact(ifd, g_rec, rec_bytes);
        uint32_t kind;
        if (r == 0) {
            break;
        }
        if (r < 0) {
            fail(7, "truncated record");
        }
        kind = g_rec[0];
        n_rec++;
        decode_inputs(g_rec, n, &g_in);
        if (kind == (uint32_t)REC_INIT) {
            if (dp_ctrl_init(&g_ctrl, &g_cfg) != DP_OK) {
                fail(6, "dp_ctrl_init refused the configuration");
            }
            have_init = 1;
        } else if (kind == (uint32_t)REC_RESET) {
            (void)dp_ctrl_reset(&g_ctrl, &g_in);
        } else if ((kind == (uint32_t)REC_STEP) || (kind == (uint32_t)REC_PROBE) || (kind == (uint32_t)REC_SYNC)) {
            uint32_t *w = g_rpl;
            dp_status_t st;
            uint32_t stack_bytes = 0u;
            uint32_t ticks;
            uint32_t i;
            uint32_t k;
            if (!have_init) {
                /* a recording that starts with steps: initialise with its configuration once */
                if (dp_ctrl_init(&g_ctrl, &g_cfg) != DP_OK) {
                    fail(6, "dp_ctrl_init refused the configuration");
                }
                have_init = 1;
            }
            if (kind == (uint32_t)REC_SYNC) {
                if ((state_words == 0u) || (read_exact(ifd, g_state, 4u * state_words) != 1)) {
                    fail(7, "truncated state words");
                }
                dp_replay_state_load(&g_ctrl, g_state);
            }
            g_before = g_ctrl;
            g_scratch = g_ctrl;
            ticks = measured_step(&st, &stack_bytes);
            w[0] = kind;
            w[1] = (uint32_t)(int32_t)st;
            w[2] = g_out.flags;
            w[3] = g_out.alloc_iter;
            k = 4u;
            for (i = 0u; i < n; ++i) {
                w[k++] = real_word(g_out.f_cmd_N[i]);
            }
            for (i = 0u; i < n; ++i) {
                w[k++] = real_word(g_out.alpha_cmd_rad[i]);
            }
            for (i = 0u; i < 3u; ++i) {
                w[k + i] = real_word(g_out.tau_c[i]);
                w[k + 3u + i] = real_word(g_out.d_hat[i]);
                w[k + 6u + i] = real_word(g_out.chi[i]);
                w[k + 9u + i] = real_word(g_out.s_v[i]);
            }
            k += 12u;
            w[k++] = ticks;
            w[k++] = stack_bytes;
            if (st == DP_OK) {
                measure_phases(&g_in, &w[k]);
            } else {
                memset(&w[k], 0, sizeof(uint32_t) * (size_t)N_PH);
            }
            k += (uint32_t)N_PH;
            if (kind == (uint32_t)REC_PROBE) {
                const uint8_t nt = (g_before.alloc_enable != 0) ? g_before.alloc.cfg.n_thr : 0u;
                const uint32_t mask = g_in.avail_mask & ((nt >= 32u) ? 0xFFFFFFFFu : ((1u << nt) - 1u));
                if ((nt > 0u) && (mask != 0u) && (st == DP_OK)) {
                    probe_alloc(&g_before, g_out.tau_c, mask, &w[k]);
                } else {
                    memset(&w[k], 0, sizeof(uint32_t) * RPL_PROBE_WORDS);
                }
                k += RPL_PROBE_WORDS;
            }
            out_words(w, k);
        } else {
            fail(9, "unknown record kind");
        }
    }
    out_flush();
    dp_sh_close(g_ofd);
    dp_sh_close(ifd);
    dp_sh_puts("replay: ");
    dp_sh_putu(n_rec);
    dp_sh_puts(" records\n");
    dp_board_halt(0);
}
