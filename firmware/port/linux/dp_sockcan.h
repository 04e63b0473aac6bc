/**
 * @file dp_sockcan.h
 * @brief Linux port: one raw SocketCAN socket (classic CAN, 11-bit ids), non-blocking.
 *
 * The socket does not receive its own frames (CAN_RAW_RECV_OWN_MSGS off, the kernel default) but does see every
 * other sender on the interface, including other processes on the same vcan.
 */
#ifndef DP_SOCKCAN_H
#define DP_SOCKCAN_H

#include <stddef.h>
#include <stdint.h>

#include "dp_node.h"

typedef struct {
    int fd;                 /**< socket, -1 when closed */
    uint32_t n_rx;          /**< frames read */
    uint32_t n_rx_skipped;  /**< frames read but not offered: extended id, RTR, error or CAN FD frame */
    uint32_t n_tx;          /**< frames written */
    uint32_t n_tx_err;      /**< frames the kernel refused (ENOBUFS: queue full, interface down) */
} dp_sockcan_t;

/**
 * Open a raw CAN socket bound to interface ifname (e.g. "vcan0"), non-blocking.
 * @return 0, or -1 with errno set (no such interface, no CAN in the kernel).
 */
int dp_sockcan_open(dp_sockcan_t *self, const char *ifname);

/** Most frames (or interrupted reads) one dp_sockcan_read passes over before it returns. */
#define DP_SOCKCAN_SKIP_MAX 64u

/**
 * Read one frame without blocking. Frames the node cannot use (extended ids, RTR, error frames, CAN FD) are
 * skipped and counted. Cost: at most DP_SOCKCAN_SKIP_MAX read() calls.
 * @return 1 (frame read), 0 (nothing waiting, or DP_SOCKCAN_SKIP_MAX frames skipped: call again next period),
 *         -1 (socket error, errno set).
 */
int dp_sockcan_read(dp_sockcan_t *self, dp_can_frame_t *frame);

/** Write one frame. @return 0, or -1 (counted in n_tx_err, errno set). Never blocks. */
int dp_sockcan_write(dp_sockcan_t *self, const dp_can_frame_t *frame);

/** Close the socket (idempotent). */
void dp_sockcan_close(dp_sockcan_t *self);

#endif /* DP_SOCKCAN_H */
