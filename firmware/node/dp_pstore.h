/**
 * @file dp_pstore.h
 * @brief The node's parameter store: every parameter of the table, the MAVLink signing key and the signing
 *        timestamps, in versioned, CRC-protected records written atomically into two slots (A/B) of a storage
 *        device the port provides through a small vtable (read, erase, write of a slot).
 *
 * Atomicity: a save always goes to the slot that does NOT hold the set in force, with the next sequence number;
 * the other slot is never touched. At load the valid slot with the newest sequence wins. A power cut at any byte
 * of a save therefore leaves either the new set (the write completed) or the previous one (the torn slot fails its
 * CRC): the last good set is never lost (tests/node/test_pstore.c cuts every save at every byte offset).
 *
 * Record format (version 1, little-endian, byte by byte: the same image on every target):
 *
 *     header, 32 bytes
 *       0  u32 magic 0x53504648 ("HFPS")      16  u16 n_params       18 u16 n_streams
 *       4  u16 version (1)                     20  u32 payload CRC-32 (IEEE 802.3, reflected, over the payload)
 *       6  u16 header length (32)              24  u32 reserved (0)
 *       8  u32 sequence (newer: (int32)(a - b) > 0)
 *      12  u32 payload length, bytes           28  u32 header CRC-32 over bytes 0..27
 *     payload
 *       signing, 48 bytes: key[32], key_set u8, sign_outgoing u8, link_id u8, reserved u8,
 *                          timestamp u64 (10 us since 2015-01-01), reserved u32
 *       n_streams x 12 bytes: sysid u8, compid u8, link_id u8, reserved u8, timestamp u64
 *       n_params x 24 bytes:  name[16] (NUL-padded), MAV_PARAM_TYPE u8, reserved u8[3], value f32 (the PARAM_VALUE
 *                             encoding: integers by value)
 *
 * A parameter is matched by name and type: a firmware whose table changed loads what still matches, keeps the
 * default of what is new and reports what it dropped (unknown name, other type, out of the new range). The whole
 * loaded set is then validated like a parameter write (node rules, then dp_ctrl_check_cfg, in the store's copy);
 * if it is refused, the defaults stay in force with an alarm.
 *
 * The node layer never calls the port: the port calls dp_pstore_load once after dp_node_init and
 * dp_pstore_poll after every dp_node_tick, and the store calls the device only through dp_pstore_ops_t.
 * Static memory (one image buffer of DP_PSTORE_IMAGE_MAX bytes in dp_pstore_t), bounded loops.
 */
#ifndef DP_PSTORE_H
#define DP_PSTORE_H

#include "dp_node.h"

/** Largest record image (header + payload), bytes. The default table (284 parameters) needs 6896 bytes, 7088 with
 *  all DP_NODE_SIGN_STREAMS_MAX signing streams. */
#ifndef DP_PSTORE_IMAGE_MAX
#define DP_PSTORE_IMAGE_MAX 8192
#endif
#if (DP_PSTORE_IMAGE_MAX < 512) || (DP_PSTORE_IMAGE_MAX > 65536)
#error "DP_PSTORE_IMAGE_MAX must be in 512..65536"
#endif

#define DP_PSTORE_MAGIC 0x53504648u /**< "HFPS" little-endian */
#define DP_PSTORE_VERSION 1u
#define DP_PSTORE_HDR_LEN 32u
#define DP_PSTORE_SIGN_LEN 48u
#define DP_PSTORE_STREAM_LEN 12u
#define DP_PSTORE_PARAM_LEN 24u
/** Names of dropped parameters kept for the report. */
#define DP_PSTORE_DROPPED_MAX 8

/**
 * Storage device: two slots of slot_size bytes each. Every call returns 0 on success, a negative value on failure
 * (the store counts it and never retries in the same call). Offsets and lengths of write are multiples of
 * prog_align; erase sets the whole slot to 0xFF (flash) or any blank pattern; write programs bytes of an erased
 * slot (a flash backend may refuse to program a byte twice); read may read any range of a slot.
 */
typedef struct {
    int (*read)(void *ctx, uint8_t slot, uint32_t off, uint8_t *buf, uint32_t n);
    int (*erase)(void *ctx, uint8_t slot);
    int (*write)(void *ctx, uint8_t slot, uint32_t off, const uint8_t *buf, uint32_t n);
} dp_pstore_ops_t;

/** Configuration. Fill with dp_pstore_default_cfg(), then set dev_*; dp_pstore_init checks every field. */
typedef struct {
    const dp_pstore_ops_t *ops; /**< the device's vtable (all three functions required) */
    void *ctx;                  /**< the device's state, passed to every call */
    uint32_t slot_size;         /**< bytes per slot; in [DP_PSTORE_HDR_LEN, 16 MiB]; a set must fit (checked at
                                     save) */
    uint32_t prog_align;        /**< write granularity, bytes: 1, 2, 4, 8, 16 or 32 (4: word programming) */
    uint32_t ts_period_s;       /**< save when the signing timestamp has advanced this far since the last save, s;
                                     default 30 (the MAVLink signing spec asks for at least once a minute); only
                                     while a key is set; [1, 86400] */
    uint32_t ts_margin_s;       /**< added to the stored signing timestamp at load, s (covers what the node signed
                                     after the last save); default 30 (= ts_period_s); [0, 86400] */
} dp_pstore_cfg_t;

/** What a slot held at the last load. */
typedef enum {
    DP_PSTORE_SLOT_VALID = 0,   /**< header and payload CRCs good, version known */
    DP_PSTORE_SLOT_BLANK = 1,   /**< never written (erased or all zero header) */
    DP_PSTORE_SLOT_CORRUPT = 2, /**< bad magic, header CRC, length or payload CRC (e.g. a torn write) */
    DP_PSTORE_SLOT_VERSION = 3, /**< a good header of another format version */
    DP_PSTORE_SLOT_IO = 4       /**< the device refused the read */
} dp_pstore_slot_state_t;

/** Outcome of dp_pstore_load. */
typedef enum {
    DP_PSTORE_LOAD_NONE = 0,     /**< not loaded yet */
    DP_PSTORE_LOAD_OK = 1,       /**< a set was loaded (slot, seq, n_loaded, n_dropped say which and how much) */
    DP_PSTORE_LOAD_EMPTY = 2,    /**< both slots blank: first boot, defaults in force (no alarm) */
    DP_PSTORE_LOAD_CORRUPT = 3,  /**< no valid slot, at least one not blank: defaults in force, alarm raised */
    DP_PSTORE_LOAD_REFUSED = 4   /**< the newest valid set failed validation: defaults in force, alarm raised */
} dp_pstore_load_result_t;

/** Store state. Caller allocates (static storage); dp_pstore_init fills it. Read-only for callers. */
typedef struct {
    dp_pstore_cfg_t cfg;
    int initialised;
    uint8_t img[DP_PSTORE_IMAGE_MAX]; /**< the image being read or written */
    dp_node_cfg_t staged;         /**< load: the node's configuration with the stored set applied, judged as a
                                       whole before it replaces the node's (no copy on the node itself) */
    int8_t slot;                  /**< slot of the set in force (loaded or last saved); -1: none */
    uint32_t seq;                 /**< its sequence number (the next save uses seq + 1) */
    uint32_t saved_param_gen;     /**< dp_node_t.param_gen at the last load or save */
    uint32_t saved_sign_gen;      /**< dp_node_t.sign_gen at the last load or save */
    uint64_t saved_ts;            /**< signing timestamp in the last saved (or loaded) set */
    uint8_t alarm_raised;         /**< 1: this store raised DP_NODE_ALARM_STORE (it clears it on a good save) */
    uint16_t backoff;             /**< polls to wait before retrying a failed save */
    /* last load */
    dp_pstore_load_result_t load_result;
    dp_pstore_slot_state_t slot_state[2];
    uint32_t slot_seq[2];         /**< sequence of each valid slot */
    uint16_t n_loaded;            /**< stored parameters applied (or equal to the default) */
    uint16_t n_dropped;           /**< stored parameters not applied: unknown name, other type, out of range */
    uint16_t n_missing;           /**< table parameters with no usable stored record (their defaults stay) */
    uint8_t n_streams_loaded;     /**< signing streams restored */
    uint8_t key_loaded;           /**< 1: the signing key came from the store */
    char dropped[DP_PSTORE_DROPPED_MAX][DP_NODE_PARAM_NAME_LEN + 1]; /**< first dropped names */
    /* counters */
    uint32_t n_saves;             /**< sets written successfully */
    uint32_t n_save_err;          /**< saves that failed (device error or set too large): the old set stays */
    uint32_t n_read_err;          /**< device read failures at load */
    uint32_t n_slot_bad;          /**< slots found corrupt or of another version at load */
} dp_pstore_t;

/** Defaults: no device, slot_size 0 (must be set), prog_align 1, ts_period_s 30, ts_margin_s 30. */
void dp_pstore_default_cfg(dp_pstore_cfg_t *cfg);

/** Validate cfg (every field) and initialise the store (nothing read yet). @return DP_OK or DP_ERR_INVAL. */
dp_status_t dp_pstore_init(dp_pstore_t *self, const dp_pstore_cfg_t *cfg);

/**
 * Load the newest valid set into an initialised node in STANDBY, before any MAVLink input: parameters (by name and
 * type, validated as a whole), the signing key if the node has none yet (a key the port configured wins), the
 * signing timestamp and streams (dp_node_sign_restore with ts_margin_s). Queues one STATUSTEXT saying what was
 * loaded ("params: slot B seq 12, 156 loaded, 0 dropped"), one naming dropped parameters if any; raises
 * DP_NODE_ALARM_STORE when it falls back to the defaults from a non-blank store. Cost: two slot reads, two CRC
 * passes over at most DP_PSTORE_IMAGE_MAX bytes, n_params x n_table name compares, one dp_ctrl_check_cfg and one
 * dp_ctrl_init.
 * @return DP_OK (a set loaded, or an empty store: see load_result); DP_ERR_CRC (no valid set: defaults, alarm);
 *         DP_ERR_RANGE (the set failed validation: defaults, alarm); DP_ERR_INVAL (NULL); DP_ERR_STATE (store or
 *         node not initialised, node not in STANDBY).
 */
dp_status_t dp_pstore_load(dp_pstore_t *self, dp_node_t *node);

/**
 * Call after every dp_node_tick: saves when a parameter or the key changed (param_gen), a signed write was
 * accepted or a signing stream opened (sign_gen), or, with a key, the signing timestamp advanced ts_period_s
 * since the last save. At most one save per call. After a failed save it waits 50 calls before retrying.
 * @return DP_OK (saved or nothing to do); the error of dp_pstore_save.
 */
dp_status_t dp_pstore_poll(dp_pstore_t *self, dp_node_t *node);

/**
 * Save now (on shutdown, after a bulk change): erase the other slot, write the payload, then the header.
 * Clears DP_NODE_ALARM_STORE when this store raised it. On failure the set in force stays in the other slot,
 * the alarm is raised and a STATUSTEXT queued.
 * @return DP_OK; DP_ERR_FULL (the set does not fit in DP_PSTORE_IMAGE_MAX or slot_size); DP_ERR_STATE (device
 *         error, or not initialised); DP_ERR_INVAL (NULL).
 */
dp_status_t dp_pstore_save(dp_pstore_t *self, dp_node_t *node);

/** CRC-32 (IEEE 802.3, poly 0xEDB88320 reflected, init and final xor 0xFFFFFFFF). Check value "123456789" ->
 *  0xCBF43926. Pure. */
uint32_t dp_pstore_crc32(const uint8_t *buf, size_t n);

#endif /* DP_PSTORE_H */
