/*
 * excitation.c -- set points, disturbances and noise (DESIGN section 7;
 * components/runtime/signals.py).  Each channel is
 * A_step 1(t >= t_step) + A_sine sin(w (t - t_sine)) 1(t >= t_sine) at the
 * communication point; n1 and n2 add Gaussian noise of std `std`, held over
 * `period`: the value on [m P, (m+1) P) is a pure function of (seed, m),
 * SplitMix64 hashing and Box-Muller, bit for bit as the Python block where
 * libm's log, sqrt, cos and sin give the same bits.
 */
#include <math.h>
#include <stdlib.h>

#include "model.h"
#include "model_interface.h"

#define CHANNELS 8
static const char *const NAMES[CHANNELS] = {"r1", "r2", "d_in1", "d_in2",
                                            "d_out1", "d_out2", "n1", "n2"};
#define CH(c) {P_##c##_step_amplitude, P_##c##_step_time, P_##c##_sine_amplitude, \
               P_##c##_sine_frequency, P_##c##_sine_time}
static const int SIGNAL[CHANNELS][5] = {CH(r1), CH(r2), CH(d_in1), CH(d_in2),
                                        CH(d_out1), CH(d_out2), CH(n1), CH(n2)};
/* std, period, seed of n1 and n2 (channels 6 and 7) */
static const int NOISE[2][3] = {{P_n1_noise_std, P_n1_noise_period, P_n1_noise_seed},
                                {P_n2_noise_std, P_n2_noise_period, P_n2_noise_seed}};

typedef struct {
    double step, t_step, sine, frequency, t_sine, std, period;
    unsigned long long seed;
} Spec;

struct ModelBlock {
    Spec spec[CHANNELS];
    double time;
};

static unsigned long long splitmix64(unsigned long long v)
{
    v += 0x9E3779B97F4A7C15ULL;
    v = (v ^ (v >> 30)) * 0xBF58476D1CE4E5B9ULL;
    v = (v ^ (v >> 27)) * 0x94D049BB133111EBULL;
    return v ^ (v >> 31);
}

/* Python's int(f) & (2**64 - 1) for an integral double f */
static unsigned long long low64(double f)
{
    if (fabs(f) < 9223372036854775808.0) return (unsigned long long)(long long)f;
    int exponent;
    double mantissa = frexp(fabs(f), &exponent); /* |f| = m 2^e, m in [0.5, 1) */
    unsigned long long m = (unsigned long long)ldexp(mantissa, 53);
    int shift = exponent - 53;
    unsigned long long bits = shift >= 64 ? 0ULL : m << shift;
    return f < 0.0 ? ~bits + 1ULL : bits;
}

/* signals.gaussian: standard normal sample number `index` of the stream `seed` */
static double gaussian(unsigned long long seed, unsigned long long index)
{
    unsigned long long h1 = splitmix64(seed ^ splitmix64(index));
    unsigned long long h2 = splitmix64(h1);
    double u1 = ((double)(h1 >> 11) + 0.5) * 1.1102230246251565e-16; /* 2**-53 */
    double u2 = (double)(h2 >> 11) * 1.1102230246251565e-16;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * 3.141592653589793 * u2);
}

/* Excitation.update: check the merged parameters and derive the channel specs. */
static int specs(const double *p, Spec *out, Err *err)
{
    for (int k = 0; k < 2; k++) {
        double std = p[NOISE[k][0]], period = p[NOISE[k][1]];
        if (!(period > 0.0))
            return err_set(err, "%s_noise_period must be > 0, got %s", NAMES[6 + k], R(period));
        if (std < 0.0)
            return err_set(err, "%s_noise_std must be >= 0, got %s", NAMES[6 + k], R(std));
    }
    for (int c = 0; c < CHANNELS; c++) {
        Spec *s = &out[c];
        s->step = p[SIGNAL[c][0]], s->t_step = p[SIGNAL[c][1]], s->sine = p[SIGNAL[c][2]];
        s->frequency = p[SIGNAL[c][3]], s->t_sine = p[SIGNAL[c][4]];
        s->std = c >= 6 ? p[NOISE[c - 6][0]] : 0.0;
        s->period = c >= 6 ? p[NOISE[c - 6][1]] : 1.0;
        s->seed = c >= 6 ? (unsigned long long)(long long)p[NOISE[c - 6][2]] : 0ULL;
    }
    for (int c = 0; c < CHANNELS; c++) {
        const Spec *s = &out[c];
        double bound = fabs(s->step) + fabs(s->sine) + 9.0 * s->std;
        if (!isfin(bound))
            return err_set(err, "%s: step amplitude %s, sine amplitude %s and noise std %s "
                                "overflow the signal", NAMES[c], R(s->step), R(s->sine),
                           R(s->std));
    }
    return 0;
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    if (specs(p, b->spec, err)) {
        free(b);
        return NULL;
    }
    b->time = t_start;
    return b;
}

void model_free(ModelBlock *b) { free(b); }

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    (void)in;
    double t = b->time;
    for (int c = 0; c < CHANNELS; c++) {
        const Spec *s = &b->spec[c];
        double value = reached(t, s->t_step) ? s->step : 0.0;
        if (s->sine != 0.0 && reached(t, s->t_sine)) {
            double since = t - s->t_sine;
            value += s->sine * sin(s->frequency * (since > 0.0 ? since : 0.0));
        }
        if (s->std != 0.0) {
            double index = floor(t / s->period + 1e-9);
            value = isfin(index) ? value + s->std * gaussian(s->seed, low64(index)) : NAN;
        }
        if (!isfin(value))
            return err_set(err, "Excitation: %s is not finite at t = %s (its step, sine or "
                                "noise parameters overflow)", NAMES[c], R(t));
        out[c] = value;
    }
    return 0;
}

int model_tune(ModelBlock *b, const double *p, Err *err)
{
    Spec fresh[CHANNELS];
    if (specs(p, fresh, err)) return -1;
    for (int c = 0; c < CHANNELS; c++) b->spec[c] = fresh[c];
    return 0;
}

MODEL_TIME_STATE("excitation")
