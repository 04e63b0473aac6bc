/**
 * @file vec_reader.c
 * @brief See vec_reader.h. Test support only (not part of the firmware).
 */
#include "vec_reader.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int vec_fail(const vec_t *v, int line, const char *why)
{
    fprintf(stderr, "vec_reader: %s:%d: %s\n", v->path, line, why);
    return -1;
}

int vec_load(vec_t *v, const char *path)
{
    FILE *fp;
    char buf[8192];
    int line = 0;

    memset(v, 0, sizeof(*v));
    strncpy(v->path, path, sizeof(v->path) - 1);
    fp = fopen(path, "r");
    if (fp == NULL) {
        return vec_fail(v, 0, "cannot open (run the tests from the repository root; make vectors)");
    }
    while (fgets(buf, sizeof(buf), fp) != NULL) {
        char *p = buf;
        char *tok;
        ++line;
        if (strlen(buf) == sizeof(buf) - 1) {
            fclose(fp);
            return vec_fail(v, line, "line too long");
        }
        while (*p == ' ' || *p == '\t') {
            ++p;
        }
        if (*p == '#' || *p == '\n' || *p == '\r' || *p == '\0') {
            continue;
        }
        if (*p == '@') {
            tok = strtok(p + 1, " \t\r\n");
            if (tok == NULL) {
                fclose(fp);
                return vec_fail(v, line, "empty @ line");
            }
            if (strcmp(tok, "columns") == 0) {
                while ((tok = strtok(NULL, " \t\r\n")) != NULL) {
                    if (v->n_cols >= VEC_MAX_COLS || strlen(tok) >= VEC_NAME_LEN) {
                        fclose(fp);
                        return vec_fail(v, line, "too many columns or name too long");
                    }
                    strcpy(v->cols[v->n_cols++], tok);
                }
            } else {
                vec_param_t *pp;
                if (v->n_params >= VEC_MAX_PARAMS || strlen(tok) >= VEC_NAME_LEN) {
                    fclose(fp);
                    return vec_fail(v, line, "too many parameters or name too long");
                }
                pp = &v->params[v->n_params++];
                strcpy(pp->name, tok);
                while ((tok = strtok(NULL, " \t\r\n")) != NULL) {
                    char *end;
                    if (pp->n >= VEC_MAX_PVALS) {
                        fclose(fp);
                        return vec_fail(v, line, "too many parameter values");
                    }
                    pp->v[pp->n++] = strtod(tok, &end);
                    if (*end != '\0') {
                        fclose(fp);
                        return vec_fail(v, line, "malformed number");
                    }
                }
            }
            continue;
        }
        {
            int c = 0;
            if (v->n_rows >= VEC_MAX_ROWS) {
                fclose(fp);
                return vec_fail(v, line, "too many rows");
            }
            for (tok = strtok(p, " \t\r\n"); tok != NULL; tok = strtok(NULL, " \t\r\n")) {
                char *end;
                if (c >= VEC_MAX_COLS) {
                    fclose(fp);
                    return vec_fail(v, line, "too many values in row");
                }
                v->data[v->n_rows][c++] = strtod(tok, &end);
                if (*end != '\0') {
                    fclose(fp);
                    return vec_fail(v, line, "malformed number");
                }
            }
            if (c != v->n_cols) {
                fclose(fp);
                return vec_fail(v, line, "row length differs from @columns");
            }
            ++v->n_rows;
        }
    }
    fclose(fp);
    if (v->n_rows == 0) {
        return vec_fail(v, line, "no rows");
    }
    return 0;
}

const double *vec_param(const vec_t *v, const char *name, int *n)
{
    int i;
    for (i = 0; i < v->n_params; ++i) {
        if (strcmp(v->params[i].name, name) == 0) {
            if (n != NULL) {
                *n = v->params[i].n;
            }
            return v->params[i].v;
        }
    }
    return NULL;
}

double vec_param1(const vec_t *v, const char *name)
{
    int n = 0;
    const double *p = vec_param(v, name, &n);
    if (p == NULL || n < 1) {
        fprintf(stderr, "vec_reader: %s: parameter @%s missing\n", v->path, name);
        exit(2);
    }
    return p[0];
}

int vec_col(const vec_t *v, const char *name)
{
    int i;
    for (i = 0; i < v->n_cols; ++i) {
        if (strcmp(v->cols[i], name) == 0) {
            return i;
        }
    }
    return -1;
}

int vec_col_req(const vec_t *v, const char *name)
{
    int c = vec_col(v, name);
    if (c < 0) {
        fprintf(stderr, "vec_reader: %s: column %s missing\n", v->path, name);
        exit(2);
    }
    return c;
}

int vec_close(double got, double want, double atol, double rtol, double max_val)
{
    if (isinf(want)) {
        return got == (want > 0 ? max_val : -max_val);
    }
    if (isnan(got) || isnan(want)) {
        return 0;
    }
    return fabs(got - want) <= atol + rtol * fabs(want);
}
