/**
 * @file dp_udp.h
 * @brief Linux port: MAVLink over UDP. One socket bound to a local address; every packet the node sends goes to
 *        each configured peer and to each address heard from (at most DP_UDP_PEERS_MAX in all), the usual
 *        convention of MAVLink autopilots and ground stations.
 */
#ifndef DP_UDP_H
#define DP_UDP_H

#include <netinet/in.h>
#include <stddef.h>
#include <stdint.h>

/** Most peers (configured + learnt); a sender beyond that is still heard but not answered (counted). */
#define DP_UDP_PEERS_MAX 8

typedef struct {
    int fd;
    struct sockaddr_in peers[DP_UDP_PEERS_MAX];
    unsigned n_peers;
    uint32_t n_rx_bytes;
    uint32_t n_rx_datagrams;
    uint32_t n_tx_bytes;
    uint32_t n_tx_err;       /**< sendto failures (no listener: ECONNREFUSED, buffer full) */
    uint32_t n_peer_overflow;/**< datagrams from an address that did not fit in the peer table */
} dp_udp_t;

/** Parse "HOST:PORT" (IPv4 dotted quad or "localhost"). @return 0 or -1. */
int dp_udp_parse_addr(const char *text, struct sockaddr_in *out);

/** Open a non-blocking UDP socket bound to bind_addr. @return 0 or -1 (errno set). */
int dp_udp_open(dp_udp_t *self, const struct sockaddr_in *bind_addr);

/** Add a fixed peer. @return 0, or -1 if the table is full. */
int dp_udp_add_peer(dp_udp_t *self, const struct sockaddr_in *peer);

/**
 * Read one datagram without blocking into buf (at most cap bytes); the sender becomes a peer.
 * @return bytes read (> 0), 0 when nothing is waiting, -1 on a socket error.
 */
long dp_udp_read(dp_udp_t *self, uint8_t *buf, size_t cap);

/** Send buf as one datagram to every peer. Failures are counted, never fatal. */
void dp_udp_send(dp_udp_t *self, const uint8_t *buf, size_t n);

void dp_udp_close(dp_udp_t *self);

#endif /* DP_UDP_H */
