/**
 * @file dp_sockcan.c
 * @brief Linux port: raw SocketCAN socket. See dp_sockcan.h.
 */
#define _GNU_SOURCE
#include "dp_sockcan.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

int dp_sockcan_open(dp_sockcan_t *self, const char *ifname)
{
    struct sockaddr_can addr;
    struct ifreq ifr;
    int fd;
    int flags;

    memset(self, 0, sizeof(*self));
    self->fd = -1;
    if ((ifname == NULL) || (strlen(ifname) >= sizeof(ifr.ifr_name))) {
        errno = EINVAL;
        return -1;
    }
    fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        return -1;
    }
    memset(&ifr, 0, sizeof(ifr));
    memcpy(ifr.ifr_name, ifname, strlen(ifname));
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        (void)close(fd);
        return -1;
    }
    memset(&addr, 0, sizeof(addr));
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
        (void)close(fd);
        return -1;
    }
    flags = fcntl(fd, F_GETFL, 0);
    if ((flags < 0) || (fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0)) {
        (void)close(fd);
        return -1;
    }
    self->fd = fd;
    return 0;
}

int dp_sockcan_read(dp_sockcan_t *self, dp_can_frame_t *frame)
{
    struct can_frame cf;
    unsigned k;
    /* Bounded: each pass consumes one frame (or one EINTR); a skipped frame loops to the next one, at most
     * DP_SOCKCAN_SKIP_MAX passes, so a flood of unusable frames cannot hold the caller. */
    for (k = 0u; k < DP_SOCKCAN_SKIP_MAX; ++k) {
        const ssize_t n = read(self->fd, &cf, sizeof(cf));
        if (n < 0) {
            if ((errno == EAGAIN) || (errno == EWOULDBLOCK)) {
                return 0;
            }
            if (errno == EINTR) {
                continue;
            }
            return -1;
        }
        if ((size_t)n != sizeof(cf)) {
            ++self->n_rx_skipped; /* CAN FD frame (72 bytes) or a short read */
            continue;
        }
        ++self->n_rx;
        if ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0u) {
            ++self->n_rx_skipped;
            continue;
        }
        frame->id = cf.can_id & CAN_SFF_MASK;
        frame->len = (cf.len > 8u) ? 8u : cf.len;
        memcpy(frame->data, cf.data, 8);
        return 1;
    }
    return 0; /* only unusable frames so far: the rest waits for the next call */
}

int dp_sockcan_write(dp_sockcan_t *self, const dp_can_frame_t *frame)
{
    struct can_frame cf;
    ssize_t n;
    memset(&cf, 0, sizeof(cf));
    cf.can_id = frame->id & CAN_SFF_MASK;
    cf.len = (frame->len > 8u) ? 8u : frame->len;
    memcpy(cf.data, frame->data, cf.len);
    do {
        n = write(self->fd, &cf, sizeof(cf));
    } while ((n < 0) && (errno == EINTR));
    if (n != (ssize_t)sizeof(cf)) {
        ++self->n_tx_err;
        return -1;
    }
    ++self->n_tx;
    return 0;
}

void dp_sockcan_close(dp_sockcan_t *self)
{
    if (self->fd >= 0) {
        (void)close(self->fd);
        self->fd = -1;
    }
}
