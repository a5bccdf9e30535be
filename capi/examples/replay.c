/*
 * replay: a flight log through the estimator's C API, written against am.h
 * alone (C99).
 *
 *   replay METHOD [BANDWIDTH_HZ] < log.csv > forces.csv
 *
 * METHOD is static, dynamic, dynamic-filtered, momentum, arm-only, weighted,
 * kalman or fixed-lag; BANDWIDTH_HZ (default 10) sets the filter of the two
 * that have one. The log is the `am estimate` format for model planar4: a header of
 * column names, then one row per sample; the columns t, the coordinates,
 * the speeds and the inputs are found by name (any order, other columns
 * ignored), each row's inputs acting from its t until the next row. The
 * output is `t,fx,fy,sigma_min`, one row per input row, NaN where the
 * method has no estimate yet, numbers to 17 significant digits so that
 * they read back exactly. The fixed-lag smoother hands each row on the
 * lag later (am_planar4_estimator_output_time says which), the last ones
 * at the end (am_planar4_estimator_flush).
 *
 * Exit status: 0 on success; 1 for a sample the estimator rejects (its
 * line and the status message on stderr); 2 for a usage or log error.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "am.h"

#define MAX_LINE 65536
#define MAX_COLUMNS 1024

static const char *method_names[] = {"static",   "dynamic",  "dynamic-filtered", "momentum",
                                     "arm-only", "weighted", "kalman",           "fixed-lag"};

/* Splits `line` at commas in place; returns the number of fields. */
static int split(char *line, char **fields, int max) {
    int n = 0;
    char *p = line;
    line[strcspn(line, "\r\n")] = '\0';
    while (n < max) {
        fields[n++] = p;
        p = strchr(p, ',');
        if (!p) {
            break;
        }
        *p++ = '\0';
    }
    return n;
}

static int find(char **header, int n, const char *name) {
    for (int i = 0; i < n; i++) {
        if (strcmp(header[i], name) == 0) {
            return i;
        }
    }
    return -1;
}

static int number(const char *text, double *out) {
    char *end;
    errno = 0;
    *out = strtod(text, &end);
    return end != text && *end == '\0' && errno == 0;
}

static void print_row(double t, const double *force, double sigma_min, int has_estimate) {
    if (has_estimate) {
        printf("%.17g,%.17g,%.17g,%.17g\n", t, force[0], force[1], sigma_min);
    } else {
        printf("%.17g,NaN,NaN,NaN\n", t);
    }
}

int main(int argc, char **argv) {
    int method = -1;
    double bandwidth = 10.0;
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: %s METHOD [BANDWIDTH_HZ] < log.csv > forces.csv\n", argv[0]);
        return 2;
    }
    for (int i = 0; i < (int)(sizeof method_names / sizeof method_names[0]); i++) {
        if (strcmp(argv[1], method_names[i]) == 0) {
            method = i;
        }
    }
    if (method < 0 || (argc == 3 && !number(argv[2], &bandwidth))) {
        fprintf(stderr, "%s: unknown method or bandwidth\n", argv[0]);
        return 2;
    }

    static char header_line[MAX_LINE], line[MAX_LINE];
    char *header[MAX_COLUMNS], *fields[MAX_COLUMNS];
    if (!fgets(header_line, sizeof header_line, stdin)) {
        fprintf(stderr, "the log is empty\n");
        return 2;
    }
    int columns = split(header_line, header, MAX_COLUMNS);
    /* Column indices: t, then q, v, u in the model's order. */
    int t_col = find(header, columns, "t");
    int q_col[AM_PLANAR4_NQ], v_col[AM_PLANAR4_NV], u_col[AM_PLANAR4_NU];
    const char *missing = t_col < 0 ? "t" : NULL;
    for (size_t i = 0; i < AM_PLANAR4_NQ; i++) {
        q_col[i] = find(header, columns, am_planar4_coordinate_name(i));
        missing = q_col[i] < 0 ? am_planar4_coordinate_name(i) : missing;
    }
    for (size_t i = 0; i < AM_PLANAR4_NV; i++) {
        v_col[i] = find(header, columns, am_planar4_velocity_name(i));
        missing = v_col[i] < 0 ? am_planar4_velocity_name(i) : missing;
    }
    for (size_t i = 0; i < AM_PLANAR4_NU; i++) {
        u_col[i] = find(header, columns, am_planar4_input_name(i));
        missing = u_col[i] < 0 ? am_planar4_input_name(i) : missing;
    }
    if (missing) {
        fprintf(stderr, "the log has no column %s\n", missing);
        return 2;
    }

    am_planar4_estimator *estimator = NULL;
    am_status status = am_planar4_estimator_new((am_method)method, NULL, bandwidth, &estimator);
    if (status != AM_OK) {
        fprintf(stderr, "cannot create the estimator: %s\n", am_status_message(status));
        return 2;
    }
    printf("t,fx,fy,sigma_min\n");
    int result = 0;
    for (long line_number = 2; fgets(line, sizeof line, stdin); line_number++) {
        int n = split(line, fields, MAX_COLUMNS);
        double t, q[AM_PLANAR4_NQ], v[AM_PLANAR4_NV], u[AM_PLANAR4_NU];
        int ok = t_col < n && number(fields[t_col], &t);
        for (size_t i = 0; i < AM_PLANAR4_NQ; i++) {
            ok = ok && q_col[i] < n && number(fields[q_col[i]], &q[i]);
        }
        for (size_t i = 0; i < AM_PLANAR4_NV; i++) {
            ok = ok && v_col[i] < n && number(fields[v_col[i]], &v[i]);
        }
        for (size_t i = 0; i < AM_PLANAR4_NU; i++) {
            ok = ok && u_col[i] < n && number(fields[u_col[i]], &u[i]);
        }
        if (!ok) {
            fprintf(stderr, "line %ld: a cell is missing or not a number\n", line_number);
            result = 2;
            break;
        }
        double force[AM_PLANAR4_NF], sigma_min = 0.0;
        int has_estimate = 0;
        status = am_planar4_estimator_update(estimator, t, q, v, u, force, &sigma_min, &has_estimate);
        if (status == AM_IRREGULAR_INTERVAL) {
            fprintf(stderr, "line %ld: warning: %s\n", line_number, am_status_message(status));
            print_row(t, force, sigma_min, 0);
            continue;
        } else if (status != AM_OK) {
            fprintf(stderr, "line %ld: %s\n", line_number, am_status_message(status));
            result = 1;
            break;
        }
        /* The sample the outputs belong to: NaN while none has come out. */
        double out_t = t;
        am_planar4_estimator_output_time(estimator, &out_t);
        if (out_t == out_t) {
            print_row(out_t, force, sigma_min, has_estimate);
        }
    }
    /* The end of the log: what the fixed-lag smoother still holds. */
    for (int held = 1; result == 0 && held;) {
        double t, force[AM_PLANAR4_NF], sigma_min = 0.0;
        int has_estimate = 0;
        if (am_planar4_estimator_flush(estimator, &t, force, &sigma_min, &has_estimate, &held) != AM_OK) {
            result = 1;
        } else if (held) {
            print_row(t, force, sigma_min, has_estimate);
        }
    }
    am_planar4_estimator_free(estimator);
    return result;
}
