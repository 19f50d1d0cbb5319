/*
 * support.c -- messages, typed state data and the sample clock (support.h).
 */
#include "support.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int err_set(Err *err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->text, sizeof err->text, fmt, ap);
    va_end(ap);
    return -1;
}

int err_prefix(Err *err, const char *fmt, ...)
{
    char old[ERR_SIZE];
    memcpy(old, err->text, sizeof old);
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(err->text, sizeof err->text, fmt, ap);
    va_end(ap);
    if (n >= 0 && (size_t)n < sizeof err->text)
        snprintf(err->text + n, sizeof err->text - (size_t)n, "%s", old);
    return -1;
}

const char *repr_real(char *buf, double x)
{
    if (x != x) return strcpy(buf, "nan");
    if (x == HUGE_VAL) return strcpy(buf, "inf");
    if (x == -HUGE_VAL) return strcpy(buf, "-inf");
    if (x == 0.0) return strcpy(buf, signbit(x) ? "-0.0" : "0.0");
    char tmp[40];
    int precision;
    for (precision = 1; precision < 17; precision++) { /* the shortest that round-trips */
        snprintf(tmp, sizeof tmp, "%.*e", precision - 1, x);
        if (strtod(tmp, NULL) == x) break;
    }
    snprintf(tmp, sizeof tmp, "%.*e", precision - 1, x);
    const char *p = tmp;
    char digits[24];
    int nd = 0, negative = 0;
    if (*p == '-') {
        negative = 1;
        p++;
    }
    for (; *p && *p != 'e'; p++)
        if (*p >= '0' && *p <= '9') digits[nd++] = *p;
    int exponent = *p == 'e' ? atoi(p + 1) : 0;
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    char *o = buf;
    if (negative) *o++ = '-';
    if (exponent >= -4 && exponent < 16) { /* fixed notation, as Python's repr */
        if (exponent < 0) {
            *o++ = '0';
            *o++ = '.';
            for (int k = 0; k < -exponent - 1; k++) *o++ = '0';
            for (int k = 0; k < nd; k++) *o++ = digits[k];
        } else {
            for (int k = 0; k <= exponent; k++) *o++ = k < nd ? digits[k] : '0';
            *o++ = '.';
            if (nd > exponent + 1)
                for (int k = exponent + 1; k < nd; k++) *o++ = digits[k];
            else
                *o++ = '0';
        }
        *o = '\0';
    } else {
        *o++ = digits[0];
        if (nd > 1) {
            *o++ = '.';
            for (int k = 1; k < nd; k++) *o++ = digits[k];
        }
        sprintf(o, "e%c%02d", exponent < 0 ? '-' : '+', exponent < 0 ? -exponent : exponent);
    }
    return buf;
}

double clip(double x, double lo, double hi)
{
    double r = lo > x ? lo : x; /* Python's max(x, lo) */
    return hi < r ? hi : r;     /* min(r, hi) */
}

int isfin(double x) { return x - x == 0.0; }

int checked_limits(double u_min, double u_max, Err *err)
{
    if (!(isfin(u_min) && isfin(u_max)))
        return err_set(err, "u_min and u_max must be finite, got %s, %s", R(u_min), R(u_max));
    if (u_min > u_max)
        return err_set(err, "u_min must be <= u_max, got u_min=%s > u_max=%s", R(u_min),
                       R(u_max));
    return 0;
}

/* -- state data -------------------------------------------------------------- */

void w_bytes(Writer *w, const void *bytes, size_t n)
{
    if (w->failed) return;
    if (w->size + n > w->cap) {
        size_t cap = w->cap ? w->cap : 256;
        while (cap < w->size + n) cap *= 2;
        unsigned char *grown = (unsigned char *)realloc(w->data, cap);
        if (!grown) {
            w->failed = 1;
            return;
        }
        w->data = grown;
        w->cap = cap;
    }
    memcpy(w->data + w->size, bytes, n);
    w->size += n;
}

void w_u64(Writer *w, unsigned long long v)
{
    unsigned char b[8];
    for (int k = 0; k < 8; k++) b[k] = (unsigned char)(v >> (8 * k));
    w_bytes(w, b, 8);
}

static void w_tagged(Writer *w, char tag, unsigned long long bits)
{
    w_bytes(w, &tag, 1);
    w_u64(w, bits);
}

void w_real(Writer *w, double v)
{
    unsigned long long bits;
    memcpy(&bits, &v, sizeof bits);
    w_tagged(w, 'R', bits);
}

void w_int(Writer *w, long long v) { w_tagged(w, 'I', (unsigned long long)v); }

void w_bool(Writer *w, int v) { w_tagged(w, 'B', v ? 1u : 0u); }

unsigned long long le_u64(const unsigned char *p)
{
    unsigned long long v = 0;
    for (int k = 7; k >= 0; k--) v = (v << 8) | p[k];
    return v;
}

/* The next item if it has `tag`; else the message names the item. */
static int r_item(Reader *r, char tag, unsigned long long *bits, const char *fmt, va_list ap)
{
    char name[256];
    static const char *const WHAT[] = {"a number", "an integer", "true or false"};
    const char *what = WHAT[tag == 'R' ? 0 : tag == 'I' ? 1 : 2];
    if (r->pos + 9 > r->size) {
        vsnprintf(name, sizeof name, fmt, ap);
        return err_set(r->err, "state %s is missing (the data ends early)", name);
    }
    if (r->data[r->pos] != (unsigned char)tag) {
        vsnprintf(name, sizeof name, fmt, ap);
        return err_set(r->err, "state %s must be %s", name, what);
    }
    *bits = le_u64(r->data + r->pos + 1);
    r->pos += 9;
    return 0;
}

int r_real(Reader *r, double *out, const char *name_fmt, ...)
{
    va_list ap;
    va_start(ap, name_fmt);
    unsigned long long bits;
    int rc = r_item(r, 'R', &bits, name_fmt, ap);
    va_end(ap);
    if (rc) return rc;
    double v;
    memcpy(&v, &bits, sizeof v);
    if (!isfin(v)) {
        char name[256];
        va_start(ap, name_fmt);
        vsnprintf(name, sizeof name, name_fmt, ap);
        va_end(ap);
        return err_set(r->err, "state %s must be finite, got %s", name, R(v));
    }
    *out = v;
    return 0;
}

int r_int(Reader *r, long long lo, long long hi, long long *out, const char *name_fmt, ...)
{
    va_list ap;
    va_start(ap, name_fmt);
    unsigned long long bits;
    int rc = r_item(r, 'I', &bits, name_fmt, ap);
    va_end(ap);
    if (rc) return rc;
    long long v = (long long)bits;
    if (v < lo || v > hi) {
        char name[256];
        va_start(ap, name_fmt);
        vsnprintf(name, sizeof name, name_fmt, ap);
        va_end(ap);
        return err_set(r->err, "state %s = %lld is outside [%lld, %lld]", name, v, lo, hi);
    }
    *out = v;
    return 0;
}

int r_bool(Reader *r, int *out, const char *name_fmt, ...)
{
    va_list ap;
    va_start(ap, name_fmt);
    unsigned long long bits;
    int rc = r_item(r, 'B', &bits, name_fmt, ap);
    va_end(ap);
    if (rc) return rc;
    if (bits > 1) {
        char name[256];
        va_start(ap, name_fmt);
        vsnprintf(name, sizeof name, name_fmt, ap);
        va_end(ap);
        return err_set(r->err, "state %s must be true or false", name);
    }
    *out = (int)bits;
    return 0;
}

/* -- time ---------------------------------------------------------------------- */

double time_tolerance(double t) { return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

int is_close(double t, double s)
{
    double scale = 1.0;
    if (fabs(t) > scale) scale = fabs(t);
    if (fabs(s) > scale) scale = fabs(s);
    return fabs(t - s) <= 1e-9 * scale;
}

int reached(double t, double t_event) { return t >= t_event - time_tolerance(t_event); }

/* -- sample clock ------------------------------------------------------------- */

#define SAMPLE_TOLERANCE 1e-9
/* sample indices are 0 .. 2**62 - 1 (sampling.py): a sample that would take index
 * 2**62 is refused, and so is a state that holds it */
#define INDEX_LIMIT 4611686018427387904LL /* 2**62 */

int clock_init(SampleClock *c, double sample_time, double t_start, Err *err)
{
    if (!isfin(sample_time) || sample_time < 0.0)
        return err_set(err, "sample_time must be finite and >= 0, got %s", R(sample_time));
    c->sample_time = sample_time;
    c->t_start = t_start;
    c->next_index = 0;
    return 0;
}

int clock_is_due(const SampleClock *c, double t)
{
    if (c->sample_time == 0.0) return 1;
    double instant = c->t_start + (double)c->next_index * c->sample_time;
    return t >= instant - SAMPLE_TOLERANCE * c->sample_time;
}

int clock_index_after(const SampleClock *c, double t, long long *out, Err *err)
{
    if (c->sample_time == 0.0) {
        *out = c->next_index;
        return 0;
    }
    double ratio = (t - c->t_start) / c->sample_time + SAMPLE_TOLERANCE;
    if (!isfin(ratio) || fabs(ratio) > 4611686018427387904.0)
        return err_set(err, "t = %s is too many sample times (sample_time = %s) from the start",
                       R(t), R(c->sample_time));
    long long next = (long long)floor(ratio) + 1;
    if (next < c->next_index + 1) next = c->next_index + 1;
    if (next >= INDEX_LIMIT)
        return err_set(err, "the sample at t = %s would take sample index %lld, past the "
                            "clock's last index %lld (sample_time = %s)", R(t), next,
                       INDEX_LIMIT - 1, R(c->sample_time));
    *out = next;
    return 0;
}

void clock_save(const SampleClock *c, Writer *w) { w_int(w, c->next_index); }

int clock_load(SampleClock *c, Reader *r, const char *where)
{
    long long v;
    /* sample_time 0 samples at every point without counting: its index stays 0 */
    if (r_int(r, 0, c->sample_time == 0.0 ? 0 : INDEX_LIMIT - 1, &v, "%s.next_index", where))
        return -1;
    c->next_index = v;
    return 0;
}

int plant_outputs(const char *who, const double yp[2], double d_out1, double d_out2, double n1,
                  double n2, double *out, Err *err)
{
    out[0] = yp[0] + d_out1;
    out[1] = yp[1] + d_out2;
    out[2] = out[0] + n1;
    out[3] = out[1] + n2;
    for (int k = 0; k < 4; k++)
        if (!isfin(out[k]))
            return err_set(err, "%s: the inputs d_out1 = %s, d_out2 = %s, n1 = %s, n2 = %s make "
                                "an output non-finite", who, R(d_out1), R(d_out2), R(n1), R(n2));
    return 0;
}
