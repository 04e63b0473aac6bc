/**
 * @file holdfastd.c
 * @brief holdfastd: the holdfast DP node as a Linux daemon on SocketCAN (thruster bus) and UDP (MAVLink).
 *
 *   holdfastd [--can IFACE|none] [--mav-bind HOST:PORT] [--mav-peer HOST:PORT]... [--peers-fixed]
 *             [--peer-expiry-s S] [--key-file FILE] [--param-file FILE] [--datum LAT,LON] [--param NAME=VALUE]...
 *             [--duration-s S] [--stats FILE] [--ready-file FILE] [--quiet]
 *             [--nmea-udp [HOST:]PORT] [--nmea-serial DEVICE[:BAUD]] [--nmea-rmc] [--nmea-ths-estimated]
 *
 * Nav input: MAVLink on the UDP port, and NMEA 0183 sentences on a UDP port and / or a serial line (hfd_nmea.h).
 * "--can none" runs without a thruster bus (a bench or sensor test: no thruster is ever available, so the node
 * cannot engage).
 *
 * Boot: dp_node_init; the signing key from --key-file; the host's real-time clock as the trusted signing time
 * (when it reads after 2025-01-01); the parameter store from --param-file (dp_pstore on dp_pstore_file: every
 * parameter, the key, the signing timestamp and streams); then the --param overrides (which the store keeps).
 * After every tick the store saves what changed (dp_pstore_poll); at a clean stop it saves once more.
 *
 * One control period per cfg.ctrl.dt_s (the configuration's rate, 10 Hz by default), on absolute deadlines:
 *
 *     next = t0 + dt
 *     loop: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, next)
 *           drain the CAN socket and the UDP socket into the node (dp_node_rx_can, dp_node_rx_mavlink)
 *           dp_node_tick(now)
 *           drain the node's queues onto the wire (dp_node_tx_can, dp_node_tx_mavlink)
 *           next += dt; if the work ended after next: overrun, skip the missed deadlines (next stays on the grid)
 *
 * Deadlines never drift (they are t0 + k dt, not "now + dt"), a late tick is counted, never made up for by a
 * burst. On SIGINT or SIGTERM the loop ends at the next wake-up and every configured thruster is sent a
 * disabled, zero-thrust command (azimuth held) before the sockets close: a daemon that stops leaves no thruster
 * running on its last setpoint (the drives' command timeout is the second line of defence).
 *
 * Exit status: 0 after a clean stop, 1 on a start-up error (bad option, no interface, node init refused).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <inttypes.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <arpa/inet.h>

#include "dp_keyfile.h"
#include "dp_node.h"
#include "dp_pstore.h"
#include "dp_pstore_file.h"
#include "dp_sockcan.h"
#include "dp_udp.h"
#include "hfd_nmea.h"

#define HOLDFASTD_MAX_PARAMS 32
#define HOLDFASTD_MAV_CHUNK 1400u /* datagram payload: whole MAVLink packets, below a typical MTU */
#define HOLDFASTD_RX_MAX_PER_TICK 4096u /* bound on frames / datagrams read per tick: a flood cannot stall it */

typedef struct {
    const char *can_if;
    const char *key_path;
    const char *param_path;
    int peers_fixed;
    double peer_expiry_s;
    struct sockaddr_in mav_bind;
    struct sockaddr_in peers[DP_UDP_PEERS_MAX];
    unsigned n_peers;
    int datum_set;
    double datum_lat, datum_lon;
    const char *param_names[HOLDFASTD_MAX_PARAMS];
    float param_values[HOLDFASTD_MAX_PARAMS];
    unsigned n_params;
    double duration_s;
    const char *stats_path;
    const char *ready_path;
    int quiet;
} holdfastd_opts_t;

typedef struct {
    uint64_t ticks;
    uint64_t overruns;      /**< ticks whose work ended after the next deadline */
    uint64_t missed;        /**< deadlines skipped because of overruns */
    uint64_t max_work_ns;   /**< longest rx + tick + tx */
    uint64_t max_late_ns;   /**< latest wake-up after its deadline */
    uint64_t sum_late_ns;
    uint32_t n_can_rx_err;
    uint32_t n_udp_rx_err;
    uint32_t n_stop_frames; /**< zero-thrust frames sent at shutdown */
    int mode_at_stop;       /**< node mode when the stop came (dp_node_stop then sets STANDBY) */
} holdfastd_stats_t;

static dp_node_t g_node; /* static storage: about 20 KiB, the daemon's only large object */
static dp_pstore_t g_store; /* the parameter store's state and image buffer (static, 8 KiB) */
static dp_pstore_file_t g_store_file;
static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static uint64_t now_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static void usage(FILE *f)
{
    fputs("usage: holdfastd [--can IFACE|none] [--mav-bind HOST:PORT] [--mav-peer HOST:PORT]... [--peers-fixed]\n"
          "                 [--peer-expiry-s S] [--key-file FILE] [--param-file FILE] [--datum LAT,LON]\n"
          "                 [--param NAME=VALUE]... [--duration-s S] [--stats FILE] [--ready-file FILE] [--quiet]\n"
          "  --can         SocketCAN interface of the thruster bus (default vcan0; none: no bus, no thruster is\n"
          "                ever available: a bench or test set-up)\n"
          "  --mav-bind    local UDP address for MAVLink: nav input, ground stations (default 0.0.0.0:14555)\n"
          "  --mav-peer    also send MAVLink to this address (e.g. a ground station on 127.0.0.1:14550)\n"
          "  --peers-fixed answer and accept only the --mav-peer addresses (learn no peers)\n"
          "  --peer-expiry-s  forget a learnt peer not heard from for S seconds (default 30; 0: never)\n"
          "  --key-file    MAVLink 2 signing key: 64 hex digits, or a passphrase (key = SHA-256 of it); mode 600\n"
          "  --param-file  parameter store (parameters, key, signing timestamps); created mode 600 if absent\n"
          "  --datum       local NED origin in degrees (default: the first valid position fix)\n"
          "  --param       set a parameter of the node's table before the first tick\n"
          "  --duration-s  stop by itself after S seconds (default: run until SIGINT / SIGTERM)\n"
          "  --stats       write counters as JSON to FILE at exit\n"
          "  --ready-file  create FILE once the sockets are open and the node is initialised\n", f);
    hfd_nmea_usage(f);
}

static int takes_value(const char *opt)
{
    static const char *const valued[] = {"--can", "--mav-bind", "--mav-peer", "--datum", "--param", "--duration-s",
                                         "--stats", "--ready-file", "--key-file", "--param-file",
                                         "--peer-expiry-s"};
    size_t k;
    for (k = 0u; k < sizeof(valued) / sizeof(valued[0]); ++k) {
        if (strcmp(opt, valued[k]) == 0) {
            return 1;
        }
    }
    return hfd_nmea_takes_value(opt);
}

static int parse_args(int argc, char **argv, holdfastd_opts_t *o)
{
    int i;
    memset(o, 0, sizeof(*o));
    o->can_if = "vcan0";
    o->peer_expiry_s = 30.0;
    (void)dp_udp_parse_addr("0.0.0.0:14555", &o->mav_bind);
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            exit(0);
        } else if (strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
            continue;
        } else if (hfd_nmea_is_flag(a)) {
            (void)hfd_nmea_option(a, NULL);
            continue;
        } else if (strcmp(a, "--peers-fixed") == 0) {
            o->peers_fixed = 1;
            continue;
        }
        if (!takes_value(a)) {
            fprintf(stderr, "holdfastd: unknown option %s\n", a);
            usage(stderr);
            return -1;
        }
        if (v == NULL) {
            fprintf(stderr, "holdfastd: %s needs a value\n", a);
            return -1;
        }
        ++i;
        if (strcmp(a, "--can") == 0) {
            o->can_if = v;
        } else if (strcmp(a, "--mav-bind") == 0) {
            if (dp_udp_parse_addr(v, &o->mav_bind) != 0) {
                fprintf(stderr, "holdfastd: bad address %s (HOST:PORT)\n", v);
                return -1;
            }
        } else if (strcmp(a, "--mav-peer") == 0) {
            if ((o->n_peers >= DP_UDP_PEERS_MAX) || (dp_udp_parse_addr(v, &o->peers[o->n_peers]) != 0)) {
                fprintf(stderr, "holdfastd: bad or too many --mav-peer %s\n", v);
                return -1;
            }
            ++o->n_peers;
        } else if (strcmp(a, "--datum") == 0) {
            char *end = NULL;
            o->datum_lat = strtod(v, &end);
            if ((end == v) || (*end != ',')) {
                fprintf(stderr, "holdfastd: bad --datum %s (LAT,LON)\n", v);
                return -1;
            }
            o->datum_lon = strtod(end + 1, &end);
            if ((*end != '\0') || !(o->datum_lat > -89.0 && o->datum_lat < 89.0) ||
                !(o->datum_lon >= -180.0 && o->datum_lon <= 180.0)) {
                fprintf(stderr, "holdfastd: --datum out of range %s\n", v);
                return -1;
            }
            o->datum_set = 1;
        } else if (strcmp(a, "--param") == 0) {
            const char *eq = strchr(v, '=');
            char *end = NULL;
            if ((eq == NULL) || (eq == v) || (o->n_params >= HOLDFASTD_MAX_PARAMS)) {
                fprintf(stderr, "holdfastd: bad or too many --param %s (NAME=VALUE)\n", v);
                return -1;
            }
            o->param_values[o->n_params] = strtof(eq + 1, &end);
            if ((end == eq + 1) || (*end != '\0')) {
                fprintf(stderr, "holdfastd: bad value in --param %s\n", v);
                return -1;
            }
            o->param_names[o->n_params] = v; /* the name is the text before '=' (compared with its length) */
            ++o->n_params;
        } else if (strcmp(a, "--duration-s") == 0) {
            char *end = NULL;
            o->duration_s = strtod(v, &end);
            if ((*end != '\0') || !(o->duration_s > 0.0 && o->duration_s < 1.0e7)) {
                fprintf(stderr, "holdfastd: bad --duration-s %s\n", v);
                return -1;
            }
        } else if (strcmp(a, "--key-file") == 0) {
            o->key_path = v;
        } else if (strcmp(a, "--param-file") == 0) {
            o->param_path = v;
        } else if (strcmp(a, "--peer-expiry-s") == 0) {
            char *end = NULL;
            o->peer_expiry_s = strtod(v, &end);
            if ((*end != '\0') || !(o->peer_expiry_s >= 0.0 && o->peer_expiry_s <= 86400.0)) {
                fprintf(stderr, "holdfastd: bad --peer-expiry-s %s (0..86400)\n", v);
                return -1;
            }
        } else if (strcmp(a, "--stats") == 0) {
            o->stats_path = v;
        } else if (strcmp(a, "--ready-file") == 0) {
            o->ready_path = v;
        } else if (hfd_nmea_takes_value(a)) {
            if (hfd_nmea_option(a, v) < 0) {
                return -1;
            }
        } else {
            fprintf(stderr, "holdfastd: unknown option %s\n", a);
            usage(stderr);
            return -1;
        }
    }
    if (o->peers_fixed && o->n_peers == 0u) {
        fprintf(stderr, "holdfastd: --peers-fixed needs at least one --mav-peer\n");
        return -1;
    }
    return 0;
}

/* Every frame and datagram waiting, into the node (bounded per tick). */
static void pump_rx(dp_sockcan_t *can, dp_udp_t *udp, uint64_t t_us, holdfastd_stats_t *st)
{
    static uint8_t buf[65536];
    unsigned k;
    for (k = 0u; (can->fd >= 0) && (k < HOLDFASTD_RX_MAX_PER_TICK); ++k) {
        dp_can_frame_t f;
        const int r = dp_sockcan_read(can, &f);
        if (r <= 0) {
            if (r < 0) {
                ++st->n_can_rx_err;
            }
            break;
        }
        (void)dp_node_rx_can(&g_node, f.id, f.data, f.len, t_us); /* refusals are counted by the node */
    }
    for (k = 0u; k < HOLDFASTD_RX_MAX_PER_TICK; ++k) {
        const long n = dp_udp_read(udp, buf, sizeof(buf), t_us / 1000u);
        if (n <= 0) {
            if (n < 0) {
                ++st->n_udp_rx_err;
            }
            break;
        }
        (void)dp_node_rx_mavlink(&g_node, buf, (size_t)n, t_us);
    }
}

static void pump_tx(dp_sockcan_t *can, dp_udp_t *udp)
{
    static uint8_t buf[HOLDFASTD_MAV_CHUNK];
    dp_can_frame_t frames[DP_NODE_CAN_TXQ_LEN];
    size_t n;
    size_t i;
    unsigned k;
    n = dp_node_tx_can(&g_node, frames, DP_NODE_CAN_TXQ_LEN);
    for (i = 0u; (can->fd >= 0) && (i < n); ++i) {
        (void)dp_sockcan_write(can, &frames[i]); /* refusals counted in n_tx_err */
    }
    /* Bounded: the node's buffer holds at most DP_NODE_MAV_TXBUF_LEN bytes, each pass drains >= 1 packet. */
    for (k = 0u; k < DP_NODE_MAV_TXBUF_LEN; ++k) {
        n = dp_node_tx_mavlink(&g_node, buf, sizeof(buf));
        if (n == 0u) {
            break;
        }
        dp_udp_send(udp, buf, n);
    }
}

/* dp_node_stop: the node replaces its CAN queue with one disabled, zero-thrust command per thruster (azimuth
 * held, next alive counters); they are written straight to the bus. Bounded by the queue length. */
static void send_stop(dp_sockcan_t *can, holdfastd_stats_t *st)
{
    dp_can_frame_t frames[DP_NODE_CAN_TXQ_LEN];
    size_t n;
    size_t i;
    st->mode_at_stop = (int)g_node.mode;
    if (dp_node_stop(&g_node) != DP_OK) {
        return;
    }
    n = dp_node_tx_can(&g_node, frames, DP_NODE_CAN_TXQ_LEN);
    for (i = 0u; (can->fd >= 0) && (i < n); ++i) {
        if (dp_sockcan_write(can, &frames[i]) == 0) {
            ++st->n_stop_frames;
        }
    }
}

static void write_stats(const char *path, const holdfastd_stats_t *st, const dp_sockcan_t *can,
                        const dp_udp_t *udp, double period_s)
{
    FILE *f;
    unsigned i;
    const dp_node_t *n = &g_node;
    if (path == NULL) {
        return;
    }
    f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "holdfastd: cannot write %s: %s\n", path, strerror(errno));
        return;
    }
    fprintf(f, "{\n  \"period_s\": %.6f,\n  \"ticks\": %" PRIu64 ",\n  \"overruns\": %" PRIu64
               ",\n  \"missed\": %" PRIu64 ",\n  \"max_work_us\": %.1f,\n  \"max_late_us\": %.1f,\n"
               "  \"mean_late_us\": %.1f,\n  \"stop_frames\": %u,\n",
            period_s, st->ticks, st->overruns, st->missed, (double)st->max_work_ns / 1e3,
            (double)st->max_late_ns / 1e3, st->ticks ? (double)st->sum_late_ns / 1e3 / (double)st->ticks : 0.0,
            (unsigned)st->n_stop_frames);
    fprintf(f, "  \"can\": {\"rx\": %u, \"rx_skipped\": %u, \"tx\": %u, \"tx_err\": %u, \"rx_err\": %u},\n",
            (unsigned)can->n_rx, (unsigned)can->n_rx_skipped, (unsigned)can->n_tx, (unsigned)can->n_tx_err,
            (unsigned)st->n_can_rx_err);
    fprintf(f, "  \"udp\": {\"rx_bytes\": %u, \"rx_datagrams\": %u, \"tx_bytes\": %u, \"tx_err\": %u, "
               "\"peers\": %u, \"peer_overflow\": %u, \"peer_expired\": %u, \"rx_refused\": %u},\n",
            (unsigned)udp->n_rx_bytes, (unsigned)udp->n_rx_datagrams, (unsigned)udp->n_tx_bytes,
            (unsigned)udp->n_tx_err, udp->n_peers, (unsigned)udp->n_peer_overflow, (unsigned)udp->n_peer_expired,
            (unsigned)udp->n_rx_refused);
    fprintf(f, "  \"signing\": {\"key_set\": %u, \"require\": %u, \"sign_nav\": %u, \"time_trusted\": %u, "
               "\"n_auth_refused\": %u, \"n_sign_replay\": %u, \"n_sign_no_time\": %u, \"n_nav_unsigned\": %u, "
               "\"n_nav_source\": %u},\n",
            (unsigned)n->cfg.sign_key_set, (unsigned)n->cfg.sign_require, (unsigned)n->cfg.sign_nav,
            (unsigned)n->sign_time_trusted, (unsigned)n->n_auth_refused, (unsigned)n->n_sign_replay,
            (unsigned)n->n_sign_no_time, (unsigned)n->n_nav_unsigned, (unsigned)n->n_nav_source);
    fprintf(f, "  \"store\": {\"configured\": %d, \"load_result\": %d, \"slot\": %d, \"seq\": %u, "
               "\"n_loaded\": %u, \"n_dropped\": %u, \"n_missing\": %u, \"n_streams_loaded\": %u, "
               "\"key_loaded\": %u, \"n_saves\": %u, \"n_save_err\": %u, \"n_slot_bad\": %u},\n",
            g_store.initialised, (int)g_store.load_result, (int)g_store.slot, (unsigned)g_store.seq,
            (unsigned)g_store.n_loaded, (unsigned)g_store.n_dropped, (unsigned)g_store.n_missing,
            (unsigned)g_store.n_streams_loaded, (unsigned)g_store.key_loaded, (unsigned)g_store.n_saves,
            (unsigned)g_store.n_save_err, (unsigned)g_store.n_slot_bad);
    fprintf(f, "  \"node\": {\"mode\": %d, \"mode_after_stop\": %d, \"alarms\": %u, \"n_ticks\": %u, "
               "\"n_can_rx\": %u, "
               "\"n_can_ignored\": %u, \"n_can_txq_full\": %u, \"n_mav_rx_bytes\": %u, \"n_mav_rx_msgs\": %u, "
               "\"n_mav_crc\": %u, \"n_mav_parse_err\": %u, \"n_mav_unhandled\": %u, \"n_mav_bad_payload\": %u, "
               "\"n_mav_tx_full\": %u, \"n_nav_ok\": %u, \"n_nav_rejected\": %u, \"n_nav_stale_ticks\": %u, "
               "\"n_param_set_ok\": %u, \"n_param_set_rejected\": %u, \"n_cmd_ok\": %u, \"n_cmd_rejected\": %u, "
               "\"n_mode_changes\": %u, \"n_time_backwards\": %u, \"ctrl_n_steps\": %u},\n",
            st->mode_at_stop, (int)n->mode, (unsigned)n->alarms, (unsigned)n->n_ticks, (unsigned)n->n_can_rx,
            (unsigned)n->n_can_ignored, (unsigned)n->n_can_txq_full, (unsigned)n->n_mav_rx_bytes,
            (unsigned)n->n_mav_rx_msgs, (unsigned)n->n_mav_crc, (unsigned)n->n_mav_parse_err,
            (unsigned)n->n_mav_unhandled, (unsigned)n->n_mav_bad_payload, (unsigned)n->n_mav_tx_full,
            (unsigned)n->n_nav_ok, (unsigned)n->n_nav_rejected, (unsigned)n->n_nav_stale_ticks,
            (unsigned)n->n_param_set_ok, (unsigned)n->n_param_set_rejected, (unsigned)n->n_cmd_ok,
            (unsigned)n->n_cmd_rejected, (unsigned)n->n_mode_changes, (unsigned)n->n_time_backwards,
            (unsigned)n->ctrl.n_steps);
    fprintf(f, "  \"nav_est\": {\"mode\": %u, \"n_accepted_pos\": %u, \"n_accepted_hdg\": %u, \"n_rejected_pos\": %u, "
               "\"n_rejected_hdg\": %u},\n",
            (unsigned)n->ctrl.nav.mode, (unsigned)n->ctrl.nav.n_accepted[DP_NAV_POS],
            (unsigned)n->ctrl.nav.n_accepted[DP_NAV_HDG], (unsigned)n->ctrl.nav.n_rejected[DP_NAV_POS],
            (unsigned)n->ctrl.nav.n_rejected[DP_NAV_HDG]);
    hfd_nmea_stats(f, n);
    fputs("  \"thrusters\": [", f);
    for (i = 0u; i < (unsigned)n->cfg.ctrl.alloc.n_thr; ++i) {
        const dp_node_thr_t *t = &n->thr[i];
        fprintf(f, "%s\n    {\"available\": %u, \"reason\": %d, \"n_fb_ok\": %u, \"n_fb_crc\": %u, "
                   "\"n_fb_seq\": %u, \"n_fb_len\": %u, \"n_fb_range\": %u, \"n_timeouts\": %u, \"n_faults\": %u}",
                i ? "," : "", (unsigned)t->available, (int)t->reason, (unsigned)t->n_fb_ok, (unsigned)t->n_fb_crc,
                (unsigned)t->n_fb_seq, (unsigned)t->n_fb_len, (unsigned)t->n_fb_range, (unsigned)t->n_timeouts,
                (unsigned)t->n_faults);
    }
    fputs("\n  ]\n}\n", f);
    (void)fclose(f);
}

/* 10 us units since 2015-01-01 00:00 UTC (Unix 1420070400) from the real-time clock; 0 if the clock reads before
 * 2025-01-01 (an unset clock is no trusted time). */
static uint64_t realtime_sign_ts(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_REALTIME, &ts) != 0 || ts.tv_sec < 1735689600) {
        return 0u;
    }
    return ((uint64_t)ts.tv_sec - 1420070400u) * 100000u + (uint64_t)ts.tv_nsec / 10000u;
}

/* Key file, trusted time, parameter store: in this order (a stored key is used only if no key file is given). */
static int boot_signing_and_store(const holdfastd_opts_t *opt)
{
    char err[256];
    const uint64_t ts = realtime_sign_ts();
    if (opt->key_path != NULL) {
        uint8_t key[DP_NODE_SIGN_KEY_LEN];
        int is_hex = 0;
        if (dp_keyfile_load(opt->key_path, key, &is_hex, err, sizeof(err)) != 0) {
            fprintf(stderr, "holdfastd: key file refused: %s\n", err);
            return -1;
        }
        (void)dp_node_set_signing(&g_node, key, g_node.cfg.sign_require, 0u);
        memset(key, 0, sizeof(key));
        if (!opt->quiet) {
            fprintf(stderr, "holdfastd: signing key from %s (%s)\n", opt->key_path, is_hex ? "hex" : "passphrase");
        }
    }
    if (ts != 0u) {
        (void)dp_node_sign_set_time(&g_node, ts);
    }
    if (opt->param_path != NULL) {
        dp_pstore_cfg_t pc;
        dp_status_t s;
        if (dp_pstore_file_open(&g_store_file, opt->param_path, DP_PSTORE_FILE_SLOT, err, sizeof(err)) != 0) {
            fprintf(stderr, "holdfastd: parameter file refused: %s\n", err);
            return -1;
        }
        dp_pstore_default_cfg(&pc);
        pc.ops = &dp_pstore_file_ops;
        pc.ctx = &g_store_file;
        pc.slot_size = DP_PSTORE_FILE_SLOT;
        if (dp_pstore_init(&g_store, &pc) != DP_OK) {
            fprintf(stderr, "holdfastd: parameter store configuration refused\n");
            return -1;
        }
        s = dp_pstore_load(&g_store, &g_node);
        if (!opt->quiet || s != DP_OK) {
            fprintf(stderr, "holdfastd: %s: %s, slot %d seq %u, %u loaded, %u dropped\n", opt->param_path,
                    g_store.load_result == DP_PSTORE_LOAD_OK      ? "loaded"
                    : g_store.load_result == DP_PSTORE_LOAD_EMPTY ? "empty (defaults)"
                                                                  : "NO VALID SET (defaults, alarm raised)",
                    (int)g_store.slot, (unsigned)g_store.seq, (unsigned)g_store.n_loaded,
                    (unsigned)g_store.n_dropped);
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    holdfastd_opts_t opt;
    holdfastd_stats_t st;
    dp_node_cfg_t cfg;
    dp_sockcan_t can;
    dp_udp_t udp;
    struct sigaction sa;
    uint64_t period_ns;
    uint64_t t0;
    uint64_t next;
    uint64_t n_ticks_max = 0u;
    unsigned i;
    dp_status_t s;

    if (parse_args(argc, argv, &opt) != 0) {
        return 1;
    }
    memset(&st, 0, sizeof(st));

    dp_node_default_cfg(&cfg);
    if (opt.datum_set) {
        cfg.datum_set = 1u;
        cfg.datum_lat_e7 = (int32_t)(opt.datum_lat * 1e7 + (opt.datum_lat >= 0.0 ? 0.5 : -0.5));
        cfg.datum_lon_e7 = (int32_t)(opt.datum_lon * 1e7 + (opt.datum_lon >= 0.0 ? 0.5 : -0.5));
    }
    if (!(cfg.ctrl.dt_s > 0.0f && cfg.ctrl.dt_s <= 10.0f)) {
        fprintf(stderr, "holdfastd: control period %g s out of range\n", (double)cfg.ctrl.dt_s);
        return 1;
    }
    s = dp_node_init(&g_node, &cfg, now_ns() / 1000u);
    if (s != DP_OK) {
        fprintf(stderr, "holdfastd: dp_node_init refused the configuration (status %d)\n", (int)s);
        return 1;
    }
    if (boot_signing_and_store(&opt) != 0) {
        return 1;
    }
    for (i = 0u; i < opt.n_params; ++i) {
        char name[DP_NODE_PARAM_NAME_LEN + 1];
        const size_t len = (size_t)(strchr(opt.param_names[i], '=') - opt.param_names[i]);
        if (len > DP_NODE_PARAM_NAME_LEN) {
            fprintf(stderr, "holdfastd: parameter name too long in %s\n", opt.param_names[i]);
            return 1;
        }
        memcpy(name, opt.param_names[i], len);
        name[len] = '\0';
        s = dp_node_param_set(&g_node, name, opt.param_values[i]);
        if (s != DP_OK) {
            fprintf(stderr, "holdfastd: parameter %s = %g refused (status %d)\n", name,
                    (double)opt.param_values[i], (int)s);
            return 1;
        }
    }
    period_ns = (uint64_t)((double)g_node.cfg.ctrl.dt_s * 1e9 + 0.5);

    memset(&can, 0, sizeof(can));
    can.fd = -1;
    if ((strcmp(opt.can_if, "none") != 0) && (dp_sockcan_open(&can, opt.can_if) != 0)) {
        fprintf(stderr, "holdfastd: cannot open SocketCAN %s: %s\n", opt.can_if, strerror(errno));
        return 1;
    }
    if (dp_udp_open(&udp, &opt.mav_bind) != 0) {
        fprintf(stderr, "holdfastd: cannot bind UDP: %s\n", strerror(errno));
        dp_sockcan_close(&can);
        return 1;
    }
    for (i = 0u; i < opt.n_peers; ++i) {
        (void)dp_udp_add_peer(&udp, &opt.peers[i]);
    }
    if (hfd_nmea_open() != 0) {
        dp_udp_close(&udp);
        dp_sockcan_close(&can);
        return 1;
    }
    udp.fixed_only = opt.peers_fixed ? 1u : 0u;
    udp.expiry_ms = (uint32_t)(opt.peer_expiry_s * 1000.0 + 0.5);

    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    (void)sigemptyset(&sa.sa_mask);
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);

    if (opt.duration_s > 0.0) {
        n_ticks_max = (uint64_t)(opt.duration_s * 1e9 / (double)period_ns + 0.5);
    }
    if (opt.ready_path != NULL) {
        FILE *f = fopen(opt.ready_path, "w");
        if (f != NULL) {
            fprintf(f, "%ld\n", (long)getpid());
            (void)fclose(f);
        }
    }
    if (!opt.quiet) {
        char ip[INET_ADDRSTRLEN];
        (void)inet_ntop(AF_INET, &opt.mav_bind.sin_addr, ip, sizeof(ip));
        fprintf(stderr, "holdfastd: %s, MAVLink udp %s:%u, %u thrusters, period %.3f s\n",
                (can.fd < 0) ? "no CAN" : opt.can_if, ip,
                (unsigned)ntohs(opt.mav_bind.sin_port), (unsigned)g_node.cfg.ctrl.alloc.n_thr,
                (double)period_ns / 1e9);
        hfd_nmea_banner(stderr);
    }

    t0 = now_ns();
    next = t0 + period_ns;
    while (!g_stop) {
        struct timespec ts;
        uint64_t wake;
        uint64_t done;
        uint64_t t_us;
        int rc;
        ts.tv_sec = (time_t)(next / 1000000000u);
        ts.tv_nsec = (long)(next % 1000000000u);
        rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        if (rc == EINTR) {
            continue; /* a signal: g_stop decides */
        }
        wake = now_ns();
        if (wake > next) {
            const uint64_t late = wake - next;
            st.sum_late_ns += late;
            if (late > st.max_late_ns) {
                st.max_late_ns = late;
            }
        }
        t_us = wake / 1000u;
        pump_rx(&can, &udp, t_us, &st);
        hfd_nmea_pump(&g_node, t_us);
        (void)dp_node_tick(&g_node, t_us); /* every non-OK status is also a node counter or alarm */
        if (g_store.initialised) {
            (void)dp_pstore_poll(&g_store, &g_node); /* failures: counted, alarmed (STATUSTEXT) by the store */
        }
        dp_udp_expire(&udp, t_us / 1000u);
        pump_tx(&can, &udp);
        done = now_ns();
        if (done - wake > st.max_work_ns) {
            st.max_work_ns = done - wake;
        }
        ++st.ticks;
        next += period_ns;
        if (done >= next) {
            const uint64_t skip = (done - next) / period_ns + 1u;
            ++st.overruns;
            st.missed += skip;
            next += skip * period_ns;
        }
        if ((n_ticks_max != 0u) && (st.ticks >= n_ticks_max)) {
            break;
        }
    }

    send_stop(&can, &st);
    if (g_store.initialised && dp_pstore_save(&g_store, &g_node) != DP_OK) {
        fprintf(stderr, "holdfastd: final save of %s failed\n", opt.param_path);
    }
    if (!opt.quiet) {
        fprintf(stderr, "holdfastd: stopped after %" PRIu64 " ticks, %" PRIu64 " overruns, max work %.0f us, "
                        "max lateness %.0f us; %u zero-thrust commands sent\n",
                st.ticks, st.overruns, (double)st.max_work_ns / 1e3, (double)st.max_late_ns / 1e3,
                (unsigned)st.n_stop_frames);
    }
    write_stats(opt.stats_path, &st, &can, &udp, (double)period_ns / 1e9);
    hfd_nmea_close();
    dp_udp_close(&udp);
    if (can.fd >= 0) {
        dp_sockcan_close(&can);
    }
    dp_pstore_file_close(&g_store_file);
    return 0;
}
