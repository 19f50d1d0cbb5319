/*
 * support.h -- helpers shared by the native model code and the FMI layer.
 *
 * No FMI here: error messages (with doubles written like Python's repr, so
 * that every message reads as the Python FMU's does), the typed binary
 * writer and checked reader of FMU states, and the sample clock of the
 * discrete blocks (DESIGN section 2).  C99, libc and libm only.
 */
#ifndef IDOBFUZZY_SUPPORT_H
#define IDOBFUZZY_SUPPORT_H

#include <stddef.h>

#define ERR_SIZE 1024

/* The context of one model call: the message of a refusal, and the work units
 * the call's bounded loops spent (components/runtime/work.py; WORK_COST_* of
 * the generated model_interface.h). */
typedef struct {
    unsigned long long work;
    char text[ERR_SIZE];
} Err;

/* A fresh context, without clearing the whole message buffer on every call. */
#define ERR_INIT(e) ((e).work = 0, (e).text[0] = '\0')

/* Write the message (printf format); returns -1 so that `return err_set(...)` refuses. */
int err_set(Err *err, const char *fmt, ...);
/* Put text before the message: "<prefix><old message>". Returns -1. */
int err_prefix(Err *err, const char *fmt, ...);

/* `x` as Python's repr(float) writes it ("0.1", "5e-324", "1e+308", "2.0").
 * `buf` needs 32 bytes; R(x) gives one such buffer per use in an expression. */
const char *repr_real(char *buf, double x);
#define R(x) repr_real((char[32]){0}, (x))

/* Python's min(max(x, lo), hi), NaN behaviour included. */
double clip(double x, double lo, double hi);
/* interface.checked_limits: both finite and u_min <= u_max. */
int checked_limits(double u_min, double u_max, Err *err);
/* True if x is neither NaN nor infinite. */
int isfin(double x);

/* Typed binary data of an FMU state: every item is a tag byte ('R' Real,
 * 'I' Integer, 'B' Boolean) and 8 little-endian bytes. */
typedef struct {
    unsigned char *data;
    size_t size, cap;
    int failed; /* an allocation failed */
} Writer;

void w_bytes(Writer *w, const void *bytes, size_t n);
void w_u64(Writer *w, unsigned long long v);
void w_real(Writer *w, double v);
void w_int(Writer *w, long long v);
void w_bool(Writer *w, int v);

/* Reads and checks the items; a bad one fails with a message naming it
 * ("state idob.f_y.x[1] must be finite, got inf"). */
typedef struct {
    const unsigned char *data;
    size_t size, pos;
    Err *err;
} Reader;

int r_real(Reader *r, double *out, const char *name_fmt, ...);
int r_int(Reader *r, long long lo, long long hi, long long *out, const char *name_fmt, ...);
int r_bool(Reader *r, int *out, const char *name_fmt, ...);
unsigned long long le_u64(const unsigned char *p);

/* Sample clock: samples at the first communication point at or after each
 * instant t_start + j*Ts (tolerance 1e-9*Ts); Ts = 0 samples at every point. */
typedef struct {
    double sample_time, t_start;
    long long next_index;
} SampleClock;

int clock_init(SampleClock *c, double sample_time, double t_start, Err *err);
int clock_is_due(const SampleClock *c, double t);
/* The next sample index once the sample at t is taken (nothing changes); an index
 * past 2**62 - 1 is refused. */
int clock_index_after(const SampleClock *c, double t, long long *out, Err *err);
void clock_save(const SampleClock *c, Writer *w);
/* next_index in 0 .. 2**62 - 1 (0 if sample_time is 0), into a clock from clock_init. */
int clock_load(SampleClock *c, Reader *r, const char *where);

/* The plant's outputs (DESIGN 4), in the order y1, y2, y1_meas, y2_meas of both the
 * GrindingCircuit and the WrappedPlant: y = yp + d_out, y_meas = y + n; -1 naming `who`
 * and the inputs if one is not finite. */
int plant_outputs(const char *who, const double yp[2], double d_out1, double d_out2, double n1,
                  double n2, double *out, Err *err);

/* DESIGN section 2: two times closer than 1e-9*max(1, |t|, |s|) are one instant. */
int is_close(double t, double s);
double time_tolerance(double t);
/* True at the first communication point at or after t_event. */
int reached(double t, double t_event);

#endif
