/**
 * @file vec_reader.h
 * @brief Reader for the shared reference vectors in tests/vectors/ (*.txt) (written by tests/ref/reference.py).
 *
 * Format: '#' comment lines; "@name v1 v2 ..." parameter lines; "@columns c1 c2 ..." names the columns; every
 * other non-empty line is one row of numbers ("inf" = the build's DP_REAL_MAX is expected). Storage is static,
 * inside the caller's vec_t (declare it static: it is about 1.6 MB); sizes are bounded by the macros below.
 */
#ifndef VEC_READER_H
#define VEC_READER_H

#define VEC_MAX_ROWS 1024
#define VEC_MAX_COLS 192
#define VEC_MAX_PARAMS 48
#define VEC_MAX_PVALS 16
#define VEC_NAME_LEN 32

typedef struct {
    char name[VEC_NAME_LEN];
    double v[VEC_MAX_PVALS];
    int n;
} vec_param_t;

typedef struct {
    char path[256];
    vec_param_t params[VEC_MAX_PARAMS];
    int n_params;
    char cols[VEC_MAX_COLS][VEC_NAME_LEN];
    int n_cols;
    int n_rows;
    double data[VEC_MAX_ROWS][VEC_MAX_COLS];
} vec_t;

/** Load path into v. Returns 0, or -1 (and prints why) on a missing file, malformed line or size overflow. */
int vec_load(vec_t *v, const char *path);

/** Parameter values by name (n = count), or NULL if absent. */
const double *vec_param(const vec_t *v, const char *name, int *n);

/** Single parameter value by name; aborts the test program (exit 2) if absent. */
double vec_param1(const vec_t *v, const char *name);

/** Column index by name, or -1. */
int vec_col(const vec_t *v, const char *name);

/** Column index by name; aborts the test program (exit 2) if absent. */
int vec_col_req(const vec_t *v, const char *name);

/** |got - want| <= atol + rtol * |want|; want == +-inf accepts exactly +-max_val. */
int vec_close(double got, double want, double atol, double rtol, double max_val);

#endif /* VEC_READER_H */
