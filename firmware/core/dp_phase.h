/**
 * @file dp_phase.h
 * @brief Optional phase marks inside dp_ctrl_step, for measurement builds only.
 *
 * DP_PHASE_MARK(id) marks the start of phase id (DP_PHASE_END closes the last). It is empty (zero cost) unless a
 * measurement build defines DP_PHASE_MARK before this header, e.g. -DDP_PHASE_MARK(id)=dp_phase_mark(id) with a
 * board-side recorder of the counter. Production builds never define it.
 */
#ifndef DP_PHASE_H
#define DP_PHASE_H

#ifndef DP_PHASE_MARK
#define DP_PHASE_MARK(id) ((void)0)
#endif

/** Phase ids, in dp_ctrl_step's order (dp_ctrl.h). */
enum {
    DP_PHASE_VALIDATE = 0, /**< input validation and tau_T */
    DP_PHASE_OBSERVER = 1, /**< observer output, eqs. (7), (8) */
    DP_PHASE_LAW = 2,      /**< control law, eqs. (25)-(34), (46), (47) */
    DP_PHASE_ALLOC = 3,    /**< allocation, eqs. (42)-(44) */
    DP_PHASE_UPDATE = 4,   /**< observer, ADS and law state updates */
    DP_PHASE_END = 5
};

#endif /* DP_PHASE_H */
