/* Helpers for the node tests: frames built by hand from the layout in docs/node.md (not with the generated
 * codec), an independent table-driven CRC-8, and a small world that feeds nav and thruster feedback. */
#ifndef NODE_SUPPORT_H
#define NODE_SUPPORT_H

#include <stdint.h>
#include <stddef.h>
#include "dp_node.h"

/* CRC-8/SAE-J1850 by a 256-entry table built from the polynomial (independent of dp_node_crc8's bit loop). */
uint8_t ts_crc8(const uint8_t *bytes, size_t n);
/* A feedback frame of thruster i (0-based), laid out per docs/node.md. */
void ts_fb_frame(uint8_t out[8], unsigned i, uint8_t counter, int ready, int fault, int local, int running,
                 double f_N, double alpha_rad, double rpm);
/* Decode a command frame by hand; returns 0 if its CRC is right. */
int ts_cmd_decode(const dp_can_frame_t *fr, uint8_t *counter, int *enable, double *f_N, double *alpha_rad);
/* Send GLOBAL_POSITION_INT + ATTITUDE from sysid 42, component 220 (a GNSS/compass gateway) at t_us. */
void ts_nav(dp_node_t *node, int32_t lat_e7, int32_t lon_e7, double vn, double ve, double yaw, double r,
            uint64_t t_us);
/* The same from component compid of sysid 42 (a second nav source: NAV2_COMPID). */
void ts_nav_src(dp_node_t *node, uint8_t compid, int32_t lat_e7, int32_t lon_e7, double vn, double ve, double yaw,
                double r, uint64_t t_us);
/* Send one healthy feedback frame for each of the n_thr thrusters with the given thrust/azimuth. */
void ts_fb_all(dp_node_t *node, uint8_t counter, const double *f_N, const double *alpha, uint64_t t_us);
/* Drain and discard both output queues. */
void ts_drain(dp_node_t *node);

#define TS_LAT0 595000000  /* 59.5 deg N */
#define TS_LON0 105000000  /* 10.5 deg E */

#endif
