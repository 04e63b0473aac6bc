/**
 * @file dp_node_navsel.h
 * @brief More than one nav source (DP2 redundancy): per-source plausibility monitors and the selection rule that
 *        feeds the controller from the healthy sources. Types of the node state; the functions are the node's
 *        (dp_node_navsel.c, called by the core and the MAVLink adapter through dp_node_priv.h).
 *
 * Sources: A = the bound nav source of today (NAV_SYSID / NAV_COMPID), B = the component NAV2_COMPID of the same
 * system (0: not configured, the default; then the node has one source and behaves exactly as without this
 * module). Each source is a (position, heading) stream: GLOBAL_POSITION_INT + ATTITUDE from its component.
 *
 * Per source: the dp_mon nav rules (jump gate, frozen runs, dead reckoning; A: dp_node_t.mon, B: navsel.mon_b),
 * plus one cross-check the second source makes possible: identical positions of one source for freeze_s while
 * thrust acts are a frozen run as soon as another source in use has moved during that run (two consecutive
 * samples of it in the blend differ; dp_mon_t.peer_live).
 *
 * Selection (position and heading each, docs/node.md "Two nav sources"):
 *   a source is usable for a quantity when its last sample was accepted by its monitor and is no older than
 *   nav_stale_us; a usable source enters the blend when no source is in it, or when it agrees with the present
 *   output within dis_m (dis_yaw_rad); it leaves it when it is no longer usable;
 *   output = mean of the sources in the blend + b, where b is the bumpless offset: whenever the set of sources in
 *   the blend changes, b absorbs the step of the mean (the output does not move), then b ramps to 0 at ramp_m_s
 *   (ramp_yaw_rad_s); velocity and yaw rate: the mean, no offset;
 *   two sources in the blend farther apart than dis_m (dis_yaw_rad), or a usable source held out because it
 *   disagrees with the output: DP_NODE_ALARM_NAV_DISAGREE (both stay in: with two references the node cannot
 *   tell which one is wrong; the operator deselects one);
 *   a source out of the blend because its monitor rejects it or it fell silent has its reckoning set to the output
 *   every tick (dp_mon_nav_anchor): its gate judges it against the other reference when it comes back;
 *   no source in the blend: the dead reckoning of the source accepted last stands in (up to mon.dr_max_s:
 *   DP_NODE_ALARM_NAV_DR), then nav goes stale (hold) and times out (STANDBY) as with one source; the first source
 *   back after the reckoning or a total loss is taken as it is (b = 0: its fixes are better than either).
 * Cost per sample and per tick: constant (loops over DP_NAVSEL_MAX sources, one square root per source).
 */
#ifndef DP_NODE_NAVSEL_H
#define DP_NODE_NAVSEL_H

#include "dp_types.h"
#include "dp_mon.h"

/** Most nav sources (A, B). */
#define DP_NAVSEL_MAX 2

/** Selection configuration (parameters NAV_DIS_M, NAV_DIS_YAW, NAV_RAMP, NAV_YRAMP). */
typedef struct {
    dp_real_t dis_m;           /**< (NAV_DIS_M) disagreement limit of the positions, m, [0.01, 1000]; default 3 */
    dp_real_t dis_yaw_rad;     /**< (NAV_DIS_YAW) of the headings, rad, [1e-3, pi]; default 0.0524 (3 deg) */
    dp_real_t ramp_m_s;        /**< (NAV_RAMP) rate the bumpless position offset ramps out, m/s, [1e-3, 10];
                                    default 0.1 */
    dp_real_t ramp_yaw_rad_s;  /**< (NAV_YRAMP) same for heading, rad/s, [1e-4, 1]; default 0.0035 (0.2 deg/s) */
} dp_navsel_cfg_t;

/** Shortest interval between two announcements of one source's conditions, us: a change inside it is announced
 *  when it ends, if the conditions still differ from the announced ones (a flap inside it is never announced). */
#define DP_NAVSEL_TEXT_US 1000000u

/** Per-source condition bits (dp_navsel_src_t.flags; the MAVLink adapter names the source on every change). */
#define DP_NAVSEL_F_FROZEN   (1u << 0) /**< its position or heading is declared frozen */
#define DP_NAVSEL_F_JUMP     (1u << 1) /**< its last position or heading failed the jump gate */
#define DP_NAVSEL_F_OUT      (1u << 2) /**< configured but not in the blend (position or heading) */
#define DP_NAVSEL_F_DISAGREE (1u << 3) /**< disagrees with the other source or the output beyond the limit */

/** One source: its latest sample accepted by its monitor, local NED. */
typedef struct {
    dp_real_t x_m, y_m, vn_m_s, ve_m_s; /**< position and NED velocity */
    dp_real_t psi_rad, r_rad_s;          /**< heading and yaw rate */
    uint64_t t_pos_us, t_att_us;         /**< times of those samples */
    int32_t lat_e7, lon_e7;              /**< the position as received */
    uint64_t t_move_us;                  /**< last time its position changed between two samples in the blend */
    uint8_t have_pos, have_att;          /**< 1: a sample was accepted */
    uint8_t in_pos, in_att;              /**< 1: in the blend */
    uint8_t flags;                       /**< DP_NAVSEL_F_* now */
    uint8_t flags_announced;             /**< DP_NAVSEL_F_* the MAVLink adapter last announced */
    uint64_t t_text_us;                  /**< time of that announcement (at most one per DP_NAVSEL_TEXT_US) */
    uint32_t n_ok;                       /**< samples accepted by its monitor */
    uint32_t n_rejected;                 /**< samples rejected by its monitor (jump, frozen) */
} dp_navsel_src_t;

/** Selection state (inside dp_node_t). */
typedef struct {
    dp_mon_t mon_b[DP_NAVSEL_MAX - 1];   /**< nav monitors of sources B.. (A: dp_node_t.mon); their thruster part
                                              is unused, thrust_acts and cfg follow dp_node_t.mon */
    dp_navsel_src_t src[DP_NAVSEL_MAX];
    uint8_t n_src;                       /**< sources configured when the state was set up (1: single) */
    uint8_t have_out_pos, have_out_att;  /**< 1: an output exists */
    uint8_t dr_pos, dr_att;              /**< 1: the output is dead-reckoned (no source in the blend) */
    uint8_t disagree;                    /**< bit 0: positions, bit 1: headings disagree */
    uint8_t mask_pos, mask_att;          /**< sources in the blend (bit k), 0x80: dead-reckoned */
    uint8_t held_pos, held_att;          /**< sources that disagree (held out, or apart in the blend) */
    dp_real_t out_x_m, out_y_m, out_psi_rad; /**< the output given to the controller */
    dp_real_t b_x_m, b_y_m, b_psi_rad;   /**< bumpless offsets */
    uint64_t t_ramp_us;                  /**< last time the offsets were ramped */
    uint32_t n_switch;                   /**< changes of the set of sources in the blend */
    uint32_t n_disagree;                 /**< disagreement events (raises of the alarm) */
} dp_navsel_t;

#endif /* DP_NODE_NAVSEL_H */
