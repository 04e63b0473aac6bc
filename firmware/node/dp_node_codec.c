/**
 * @file dp_node_codec.c
 * @brief Compiles the CAN codec that cantools generates from holdfast.dbc at build time (build/gen/can/) as part
 *        of the node, so that every build of the node (host, sanitizers, Cortex-M, cffi) uses exactly that code.
 *        Nothing generated is kept in the tree.
 */
#include "holdfast_can.c"
