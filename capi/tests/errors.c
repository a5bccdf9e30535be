/*
 * Every error path of the C API, driven from C (C99, against am.h alone):
 * each bad call must return its documented status, write no output, and
 * leave the estimator exactly as it was, so that an estimator fed good and
 * bad samples produces, bit for bit, what one fed only the good ones does.
 * Exit status 0 when every check holds; each failure is printed.
 */
#include <math.h>
#include <stdalign.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "am.h"

static int failures = 0;

#define CHECK(cond)                                                         \
    do {                                                                    \
        if (!(cond)) {                                                      \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                     \
        }                                                                   \
    } while (0)

#define EXPECT(call, status)                                                               \
    do {                                                                                   \
        am_status got_ = (call);                                                           \
        if (got_ != (status)) {                                                            \
            fprintf(stderr, "%s:%d: %s returned %d (%s), expected %s\n", __FILE__, __LINE__, #call, \
                    (int)got_, am_status_message(got_), #status);                           \
            failures++;                                                                    \
        }                                                                                  \
    } while (0)

/* A sample of planar4 hovering with the arm bent a little. */
static void sample(int k, double q[AM_PLANAR4_NQ], double v[AM_PLANAR4_NV], double u[AM_PLANAR4_NU]) {
    for (int i = 0; i < AM_PLANAR4_NQ; i++) {
        q[i] = 0.1 * sin(0.01 * k + i);
        v[i] = 0.2 * cos(0.02 * k + i);
    }
    u[0] = 2.65;
    u[1] = 2.7;
    u[2] = 1.0;
    u[3] = 0.2;
}

static void names_and_defaults(void) {
    for (int s = AM_OK; s <= AM_FILTER_DIVERGED; s++) {
        CHECK(am_status_message((am_status)s) != NULL);
        for (int r = AM_OK; r < s; r++) {
            CHECK(strcmp(am_status_message((am_status)s), am_status_message((am_status)r)) != 0);
        }
    }
    CHECK(strcmp(am_status_message((am_status)99), "unknown status") == 0);
    CHECK(strcmp(am_planar4_parameter_name(0), "gravity") == 0);
    CHECK(am_planar4_parameter_name(AM_PLANAR4_NP - 1) != NULL);
    CHECK(am_planar4_parameter_name(AM_PLANAR4_NP) == NULL);
    CHECK(strcmp(am_planar4_coordinate_name(2), "theta") == 0);
    CHECK(strcmp(am_planar4_velocity_name(2), "thetad") == 0);
    CHECK(strcmp(am_planar4_input_name(3), "tau_t2") == 0);
    CHECK(am_planar4_input_name(AM_PLANAR4_NU) == NULL);
    CHECK(strcmp(am_spatial4_velocity_name(3), "wx") == 0);

    double p[AM_PLANAR4_NP];
    EXPECT(am_planar4_default_parameters(NULL, AM_PLANAR4_NP), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_default_parameters(p, AM_PLANAR4_NP - 1), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_default_parameters(p, AM_PLANAR4_NP), AM_OK);
    CHECK(p[0] == 9.81);
}

static void construction(void) {
    am_planar4_estimator *e = (am_planar4_estimator *)(uintptr_t)0x1;
    double p[AM_PLANAR4_NP];
    am_planar4_default_parameters(p, AM_PLANAR4_NP);
    EXPECT(am_planar4_estimator_new(AM_METHOD_STATIC, NULL, 10.0, NULL), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_new((am_method)(AM_METHOD_FIXED_LAG + 1), NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_new((am_method)-1, NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_new(AM_METHOD_MOMENTUM, NULL, -1.0, &e), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_new(AM_METHOD_DYNAMIC_FILTERED, NULL, NAN, &e), AM_INVALID_ARGUMENT);
    p[1] = -0.5; /* base_mass */
    EXPECT(am_planar4_estimator_new(AM_METHOD_DYNAMIC, p, 10.0, &e), AM_INVALID_PARAMETERS);
    CHECK(e == (am_planar4_estimator *)(uintptr_t)0x1); /* untouched on error */
    /* A bandwidth is ignored by the methods that do not filter. */
    EXPECT(am_planar4_estimator_new(AM_METHOD_STATIC, NULL, -1.0, &e), AM_OK);
    am_planar4_estimator_free(e);
    am_planar4_estimator_free(NULL);

    /* Caller storage: too small, misaligned, NULL; then a working one. */
    static alignas(64) unsigned char storage[1 << 16];
    size_t size = am_planar4_estimator_size(), align = am_planar4_estimator_align();
    CHECK(size > 0 && size <= sizeof storage && align > 0 && align <= 64);
    EXPECT(am_planar4_estimator_init(NULL, size, AM_METHOD_MOMENTUM, NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_init(storage, size - 1, AM_METHOD_MOMENTUM, NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    if (align > 1) {
        EXPECT(am_planar4_estimator_init(storage + 1, size, AM_METHOD_MOMENTUM, NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    }
    EXPECT(am_planar4_estimator_init(storage, size, AM_METHOD_MOMENTUM, NULL, 10.0, NULL), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_init(storage, size, (am_method)42, NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    p[1] = 0.5;
    EXPECT(am_planar4_estimator_init(storage, size, AM_METHOD_MOMENTUM, p, 10.0, &e), AM_OK);
    CHECK((void *)e == (void *)storage);

    /* The storage estimator matches a heap one, sample for sample. */
    am_planar4_estimator *heap = NULL;
    EXPECT(am_planar4_estimator_new(AM_METHOD_MOMENTUM, NULL, 10.0, &heap), AM_OK);
    for (int k = 0; k < 50; k++) {
        double q[AM_PLANAR4_NQ], v[AM_PLANAR4_NV], u[AM_PLANAR4_NU], f1[2] = {0}, f2[2] = {0}, s1, s2;
        int h1, h2;
        sample(k, q, v, u);
        EXPECT(am_planar4_estimator_update(e, k * 1e-3, q, v, u, f1, &s1, &h1), AM_OK);
        EXPECT(am_planar4_estimator_update(heap, k * 1e-3, q, v, u, f2, &s2, &h2), AM_OK);
        CHECK(h1 == h2 && memcmp(f1, f2, sizeof f1) == 0);
    }
    am_planar4_estimator_free(e); /* a no-op for caller storage */
    am_planar4_estimator_free(heap);
}

/* Feeds k good samples to both estimators (and nothing else). */
static void good(am_planar4_estimator *a, am_planar4_estimator *b, int k, double t) {
    double q[AM_PLANAR4_NQ], v[AM_PLANAR4_NV], u[AM_PLANAR4_NU], fa[2] = {1, 2}, fb[2] = {1, 2}, sa = 0, sb = 0;
    int ha = -1, hb = -1;
    sample(k, q, v, u);
    EXPECT(am_planar4_estimator_update(a, t, q, v, u, fa, &sa, &ha), AM_OK);
    EXPECT(am_planar4_estimator_update(b, t, q, v, u, fb, &sb, &hb), AM_OK);
    CHECK(ha == hb && memcmp(fa, fb, sizeof fa) == 0 && memcmp(&sa, &sb, sizeof sa) == 0);
}

static void bad_samples_change_nothing(am_method method) {
    am_planar4_estimator *e = NULL, *reference = NULL;
    EXPECT(am_planar4_estimator_new(method, NULL, 5.0, &e), AM_OK);
    EXPECT(am_planar4_estimator_new(method, NULL, 5.0, &reference), AM_OK);
    double q[AM_PLANAR4_NQ], v[AM_PLANAR4_NV], u[AM_PLANAR4_NU], f[2] = {7, 7}, sigma = 7;
    int has = 7;
    int k = 0;
    for (; k < 20; k++) {
        good(e, reference, k, k * 1e-3);
    }
    double t = (k - 1) * 1e-3;
    sample(k, q, v, u);
    /* NULL arguments */
    EXPECT(am_planar4_estimator_update(NULL, t + 1e-3, q, v, u, f, &sigma, &has), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, NULL, v, u, f, &sigma, &has), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, NULL, u, f, &sigma, &has), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, NULL, f, &sigma, &has), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, NULL, &sigma, &has), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, NULL), AM_INVALID_ARGUMENT);
    /* bad values */
    q[3] = NAN;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_NOT_FINITE);
    sample(k, q, v, u);
    v[5] = INFINITY;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_NOT_FINITE);
    sample(k, q, v, u);
    EXPECT(am_planar4_estimator_update(e, NAN, q, v, u, f, &sigma, &has), AM_NOT_FINITE);
    u[3] = -0.1;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_NEGATIVE_TENSION);
    sample(k, q, v, u);
    EXPECT(am_planar4_estimator_update(e, t, q, v, u, f, &sigma, &has), AM_TIME_NOT_INCREASING);
    EXPECT(am_planar4_estimator_update(e, t - 1.0, q, v, u, f, &sigma, &has), AM_TIME_NOT_INCREASING);
    /* Finite but absurd values and times: refused, and nothing is wedged. */
    sample(k, q, v, u);
    q[0] = 1e154;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_IMPLAUSIBLE);
    sample(k, q, v, u);
    v[2] = -1e200;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_IMPLAUSIBLE);
    sample(k, q, v, u);
    u[0] = 1e308;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_IMPLAUSIBLE);
    u[0] = -5.0;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_IMPLAUSIBLE);
    sample(k, q, v, u);
    u[3] = 1e308;
    EXPECT(am_planar4_estimator_update(e, t + 1e-3, q, v, u, f, &sigma, &has), AM_IMPLAUSIBLE);
    sample(k, q, v, u);
    EXPECT(am_planar4_estimator_update(e, 1e9, q, v, u, f, &sigma, &has), AM_TIME_JUMP);
    EXPECT(am_planar4_estimator_update(e, 1e308, q, v, u, f, &sigma, &has), AM_IMPLAUSIBLE); /* beyond max_time */
    if (method == AM_METHOD_DYNAMIC || method == AM_METHOD_DYNAMIC_FILTERED) {
        /* 0.1 ms after a run of 1 ms intervals: skipped. */
        EXPECT(am_planar4_estimator_update(e, t + 1e-4, q, v, u, f, &sigma, &has), AM_IRREGULAR_INTERVAL);
    }
    /* bad parameters: a negative link mass */
    double p[AM_PLANAR4_NP];
    am_planar4_default_parameters(p, AM_PLANAR4_NP);
    size_t link1_mass = 0;
    while (am_planar4_parameter_name(link1_mass) && strcmp(am_planar4_parameter_name(link1_mass), "link1_mass") != 0) {
        link1_mass++;
    }
    CHECK(link1_mass < AM_PLANAR4_NP);
    p[link1_mass] = -1.0;
    EXPECT(am_planar4_estimator_set_parameters(e, p), AM_INVALID_PARAMETERS);
    EXPECT(am_planar4_estimator_set_parameters(e, NULL), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_set_parameters(NULL, p), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_reset(NULL), AM_INVALID_ARGUMENT);
    CHECK(f[0] == 7 && f[1] == 7 && sigma == 7 && has == 7); /* no output written */
    /* Nothing was lost: the next good samples agree bit for bit. */
    for (; k < 40; k++) {
        good(e, reference, k, k * 1e-3);
    }
    /* A valid parameter change keeps the state (both get it). */
    am_planar4_default_parameters(p, AM_PLANAR4_NP);
    EXPECT(am_planar4_estimator_set_parameters(e, p), AM_OK);
    EXPECT(am_planar4_estimator_set_parameters(reference, p), AM_OK);
    good(e, reference, k, k * 1e-3);
    EXPECT(am_planar4_estimator_reset(e), AM_OK);
    EXPECT(am_planar4_estimator_reset(reference), AM_OK);
    good(e, reference, 0, 0.0);
    am_planar4_estimator_free(e);
    am_planar4_estimator_free(reference);
}

static void spatial_quaternion(void) {
    am_spatial4_estimator *e = NULL;
    EXPECT(am_spatial4_estimator_new(AM_METHOD_STATIC, NULL, 10.0, &e), AM_OK);
    double q[AM_SPATIAL4_NQ] = {0}, v[AM_SPATIAL4_NV] = {0}, u[AM_SPATIAL4_NU] = {1.3, 1.3, 1.3, 1.3, 0, 0, 0, 0};
    double f[AM_SPATIAL4_NF];
    int has = 0;
    q[3] = 1.002; /* a norm off by 2e-3 */
    EXPECT(am_spatial4_estimator_update(e, 0.0, q, v, u, f, NULL, &has), AM_QUATERNION_NOT_UNIT);
    q[3] = 1.0005; /* within 1e-3: normalised */
    EXPECT(am_spatial4_estimator_update(e, 0.0, q, v, u, f, NULL, &has), AM_OK);
    CHECK(has == 1);
    am_spatial4_estimator_free(e);
}

/* A handle that is not a live estimator of its model is refused, never used:
 * never initialised, freed, or another model's. The size macros reserve
 * enough static storage. */
static void handles_are_checked(void) {
    CHECK(am_planar4_estimator_size() <= AM_PLANAR4_ESTIMATOR_SIZE);
    CHECK(am_planar4_estimator_align() <= AM_PLANAR4_ESTIMATOR_ALIGN);
    CHECK(am_planar2_estimator_size() <= AM_PLANAR2_ESTIMATOR_SIZE);
    CHECK(am_spatial4_estimator_size() <= AM_SPATIAL4_ESTIMATOR_SIZE);
    CHECK(am_spatial4_estimator_align() <= AM_SPATIAL4_ESTIMATOR_ALIGN);
    CHECK(am_hexa3_estimator_size() <= AM_HEXA3_ESTIMATOR_SIZE);

    static alignas(AM_PLANAR4_ESTIMATOR_ALIGN) unsigned char storage[AM_PLANAR4_ESTIMATOR_SIZE];
    double q[AM_PLANAR4_NQ], v[AM_PLANAR4_NV], u[AM_PLANAR4_NU], f[2] = {7, 7}, sigma = 7;
    int has = 7;
    sample(0, q, v, u);
    am_planar4_estimator *never = (am_planar4_estimator *)storage; /* zeroed, never initialised */
    EXPECT(am_planar4_estimator_update(never, 0.0, q, v, u, f, &sigma, &has), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_reset(never), AM_INVALID_ARGUMENT);
    memset(storage, 0xa5, sizeof storage); /* garbage */
    EXPECT(am_planar4_estimator_update(never, 0.0, q, v, u, f, &sigma, &has), AM_INVALID_ARGUMENT);
    CHECK(has == 7 && f[0] == 7 && sigma == 7);
    am_planar4_estimator_free(never); /* not live: a no-op, not a free of static storage */

    am_planar4_estimator *e = NULL;
    EXPECT(am_planar4_estimator_init(storage, sizeof storage, AM_METHOD_MOMENTUM, NULL, 10.0, &e), AM_OK);
    EXPECT(am_planar4_estimator_update(e, 0.0, q, v, u, f, &sigma, &has), AM_OK);

    /* Another model's handle. */
    am_spatial4_estimator *other = NULL;
    EXPECT(am_spatial4_estimator_new(AM_METHOD_STATIC, NULL, 10.0, &other), AM_OK);
    EXPECT(am_planar4_estimator_update((am_planar4_estimator *)(void *)other, 1e-3, q, v, u, f, &sigma, &has),
           AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_reset((am_planar4_estimator *)(void *)other), AM_INVALID_ARGUMENT);
    am_spatial4_estimator_free(other);

    /* A freed handle: its magic word is cleared before its memory goes back
     * (reading it afterwards is what a buggy caller does; the library
     * refuses it as long as the allocator has not reused the memory). */
    am_planar4_estimator *freed = NULL;
    EXPECT(am_planar4_estimator_new(AM_METHOD_MOMENTUM, NULL, 10.0, &freed), AM_OK);
    am_planar4_estimator_free(freed);
    EXPECT(am_planar4_estimator_reset(freed), AM_INVALID_ARGUMENT);
    am_planar4_estimator_free(freed); /* a double free is refused too */
}

/* The fixed-lag smoother: heap only, its lag checked, each output the
 * lag late and named by its time, the rest handed on by flush. */
static void fixed_lag(void) {
    static _Alignas(AM_PLANAR4_ESTIMATOR_ALIGN) unsigned char storage[AM_PLANAR4_ESTIMATOR_SIZE];
    am_planar4_estimator *e = NULL, *other = NULL;
    EXPECT(am_planar4_estimator_init(storage, sizeof storage, AM_METHOD_FIXED_LAG, NULL, 10.0, &e), AM_INVALID_ARGUMENT);
    CHECK(e == NULL);
    EXPECT(am_planar4_estimator_new(AM_METHOD_FIXED_LAG, NULL, 10.0, &e), AM_OK);
    EXPECT(am_planar4_estimator_new(AM_METHOD_MOMENTUM, NULL, 10.0, &other), AM_OK);
    EXPECT(am_planar4_estimator_set_lag(other, 0.01), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_set_lag(NULL, 0.01), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_set_lag(e, -0.01), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_set_lag(e, NAN), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_set_lag(e, 0.0095), AM_OK);
    double t = 1.0, f[2] = {7, 7}, sigma = 7, q[AM_PLANAR4_NQ], v[AM_PLANAR4_NV], u[AM_PLANAR4_NU];
    int has = 7, held = 7;
    EXPECT(am_planar4_estimator_output_time(e, NULL), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_output_time(e, &t), AM_OK);
    CHECK(t != t); /* NaN: nothing has come out */
    for (int k = 0; k < 30; k++) {
        sample(k, q, v, u);
        EXPECT(am_planar4_estimator_update(e, k * 1e-3, q, v, u, f, &sigma, &has), AM_OK);
        EXPECT(am_planar4_estimator_output_time(e, &t), AM_OK);
        if (k < 10) {
            CHECK(t != t && has == 0);
        } else {
            CHECK(t == (k - 10) * 1e-3 && has == (k > 10)); /* sample 0 has no estimate */
        }
    }
    EXPECT(am_planar4_estimator_flush(e, NULL, f, &sigma, &has, &held), AM_INVALID_ARGUMENT);
    EXPECT(am_planar4_estimator_flush(e, &t, f, &sigma, &has, NULL), AM_INVALID_ARGUMENT);
    for (int k = 20; k < 30; k++) {
        EXPECT(am_planar4_estimator_flush(e, &t, f, &sigma, &has, &held), AM_OK);
        CHECK(held == 1 && has == 1 && t == k * 1e-3);
    }
    EXPECT(am_planar4_estimator_flush(e, &t, f, &sigma, &has, &held), AM_OK);
    CHECK(held == 0);
    EXPECT(am_planar4_estimator_flush(other, &t, f, &sigma, &has, &held), AM_OK);
    CHECK(held == 0);
    am_planar4_estimator_free(e);
    am_planar4_estimator_free(other);
}

int main(void) {
    names_and_defaults();
    construction();
    handles_are_checked();
    for (int m = AM_METHOD_STATIC; m <= AM_METHOD_FIXED_LAG; m++) {
        bad_samples_change_nothing((am_method)m);
    }
    fixed_lag();
    spatial_quaternion();
    if (failures) {
        fprintf(stderr, "%d check(s) failed\n", failures);
        return 1;
    }
    printf("every error path behaves as documented\n");
    return 0;
}
