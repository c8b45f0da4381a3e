/* SparPlatform, native: the moored spar (Cummins equation, exact discretisation, quadratic
 * viscous drag, JONSWAP random-amplitude waves).
 *
 * A C transcription of the reference implementation in platform_unit/: the step of
 * kernel.py (advance, advance_viscous, drag_force, write_exit_state,
 * generalised_tether_force) and the wave realisation of waves.py (realise, jonswap,
 * standard_normals, excitation_coefficients, particle_velocities; drag.wave_kinematics).
 * Everything that needs scipy or the hydrodynamic database (the matrices of the exact
 * discretisation, the excitation coefficients X(omega) at the wave heading, the drag
 * description, the depths of the drag strips) is computed by the build and read from
 * resources/platform.bin (layout: read_resources below; docs/native_fmus.md). The wave
 * record is realised when the FMU is initialised, from its parameters and the seed.
 * Value references and parameter names come from the generated header awe_model.h.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "awe_model.h"
#include "awe_unit.h"

#define PI 3.141592653589793
#define RESOURCE_FILE "platform.bin"
#define RESOURCE_MAGIC "AWEPLAT2"
#define BREAKING_STEEPNESS (1.0 / 7.0)
#define GRAVITY_STEEPNESS 9.80665
#define N_QUAD 20001
/* waves.DEFAULT_RECORD_S: the wave record [s] when waves.record_length_s is null, the same
 * for every run duration (a seed and a sea state fix the sea; the run only cuts it) */
#define DEFAULT_RECORD_S 7200.0

/* drag description layout (kernel.D_*) */
enum { D_NS = 0, D_NK = 1, D_COS = 2, D_SIN = 3, D_DATA = 4 };

typedef struct {
    /* from the resources (fixed when the FMU was built) */
    int64_t n, nw, n_drag, n_depth, viscous, kinematics;
    double dt, g;
    double *phi, *g_a, *g0, *g_b; /* n x n, n x 6 (row-major) */
    double *m;                     /* [Phi | G_0 | G_b | G_a], n x (n + 18), and its input */
    double *in;
    double *omega_db, *x_re, *x_im; /* nw, nw x 6 */
    double *drag, *depth;
    double *moor; /* [K_m | B_m] rows 0..2, 3 x 12 (row-major): the mooring force */
    /* realised at initialisation */
    int built;
    int64_t n_rec;
    double *elevation, *excitation; /* N, N x 6 */
    float *kin; /* N x (ns + 1): drag.KINEMATICS_DTYPE, single precision */
    double p_ok[3];
    int follows;
    /* the dynamic state (saved by unit_state_save) */
    int64_t k, warned_h_ns;
    double *x, *work, *fd;
    double *params; /* the parameter values of the last set-up (AWE_NV) */
} platform;

/* ------------------------------------------------------------------ resources */
static int read_block(FILE *f, double **dst, int64_t count) {
    *dst = malloc((size_t)(count > 0 ? count : 1) * sizeof(double));
    if (!*dst) return -1;
    return count == 0 || fread(*dst, sizeof(double), (size_t)count, f) == (size_t)count ? 0 : -1;
}

/* resources/platform.bin: magic "AWEPLAT2"; int64 n, nw, n_drag, n_depth, viscous,
 * kinematics; float64 dt, g; Phi (n x n), G_a, G_0 = G_a - G_b, G_b (n x 6 each); omega
 * (nw), Re X, Im X (nw x 6); the drag description (n_drag); the depths below the still
 * water level of the strip midpoints and of the keel (n_depth); the mooring rows
 * [K_m | B_m][0:3] (3 x 12). All little endian. */
static int read_resources(awe_instance *c, platform *p) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", c->resource_dir, RESOURCE_FILE);
    FILE *f = fopen(path, "rb");
    if (!f) {
        awe_log(c, fmi2Error, "%s: cannot open %s (the FMU's resources)", AWE_MODEL_NAME, path);
        return -1;
    }
    char magic[8];
    int64_t head[6];
    double dg[2];
    int bad = fread(magic, 1, 8, f) != 8 || memcmp(magic, RESOURCE_MAGIC, 8) != 0 ||
              fread(head, sizeof(int64_t), 6, f) != 6 || fread(dg, sizeof(double), 2, f) != 2;
    if (!bad) {
        p->n = head[0], p->nw = head[1], p->n_drag = head[2], p->n_depth = head[3];
        p->viscous = head[4], p->kinematics = head[5];
        p->dt = dg[0], p->g = dg[1];
        bad = p->n < 12 || p->n > 100000 || p->nw < 1 || p->n_drag < 0 || p->n_depth < 0;
    }
    if (!bad) {
        int64_t n = p->n;
        bad = read_block(f, &p->phi, n * n) || read_block(f, &p->g_a, n * 6) ||
              read_block(f, &p->g0, n * 6) || read_block(f, &p->g_b, n * 6) ||
              read_block(f, &p->omega_db, p->nw) || read_block(f, &p->x_re, p->nw * 6) ||
              read_block(f, &p->x_im, p->nw * 6) || read_block(f, &p->drag, p->n_drag) ||
              read_block(f, &p->depth, p->n_depth) || read_block(f, &p->moor, 36);
    }
    if (!bad) {
        char extra;
        bad = fread(&extra, 1, 1, f) != 0;
    }
    fclose(f);
    if (bad) {
        awe_log(c, fmi2Error, "%s: %s is not a platform resource file of this version",
                AWE_MODEL_NAME, path);
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ FFT */
/* X_t = sum_k x_k exp(-2 pi i k t / n) for any n: a recursive mixed-radix Cooley-Tukey
 * transform (decimation in time over the prime factors of n, a direct DFT of each
 * factor) when the prime factors of n are small (record lengths of whole seconds are),
 * else Bluestein's chirp-z transform through a power-of-two transform. */
typedef struct {
    double re, im;
} cplx;

#define MAX_RADIX 101

typedef struct {
    int64_t n;
    int64_t factors[64];
    int n_factors;
    cplx *w; /* w[j] = exp(-2 pi i j / n) */
} fft_plan;

static int plan_fft(fft_plan *pl, int64_t n) {
    pl->n = n;
    pl->n_factors = 0;
    int64_t r = n;
    for (int64_t f = 2; r > 1 && pl->n_factors < 64;) {
        if (r % f == 0) {
            if (f > MAX_RADIX) return 1; /* a large prime factor */
            pl->factors[pl->n_factors++] = f;
            r /= f;
        } else {
            f = f == 2 ? 3 : f + 2;
            if (f > MAX_RADIX && r > 1) return 1;
        }
    }
    pl->w = malloc((size_t)n * sizeof(cplx));
    if (!pl->w) return -1;
    for (int64_t j = 0; j < n; j++) {
        double a = -2.0 * PI * (double)j / (double)n;
        pl->w[j].re = cos(a), pl->w[j].im = sin(a);
    }
    return 0;
}

static void fft_rec(const fft_plan *pl, const cplx *x, cplx *y, int64_t n, int64_t stride,
                    int level) {
    if (n == 1) {
        y[0] = x[0];
        return;
    }
    int64_t p = pl->factors[level], m = n / p, scale = pl->n / n;
    for (int64_t r = 0; r < p; r++) fft_rec(pl, x + r * stride, y + r * m, m, stride * p, level + 1);
    cplx t[MAX_RADIX];
    for (int64_t k = 0; k < m; k++) {
        for (int64_t r = 0; r < p; r++) t[r] = y[r * m + k];
        for (int64_t q = 0; q < p; q++) {
            double ar = 0.0, ai = 0.0;
            int64_t e = 0, de = k + q * m; /* exponent r (k + q m) mod n */
            for (int64_t r = 0; r < p; r++) {
                cplx w = pl->w[e * scale];
                ar += t[r].re * w.re - t[r].im * w.im;
                ai += t[r].re * w.im + t[r].im * w.re;
                e += de;
                if (e >= n) e %= n;
            }
            y[q * m + k].re = ar, y[q * m + k].im = ai;
        }
    }
}

/* In-place iterative radix-2 transform of length m (a power of two) with the twiddles of
 * pl (planned for m): X_t = sum_k x_k exp(-2 pi i k t / m). */
static void fft_pow2(const fft_plan *pl, cplx *x, int64_t m) {
    for (int64_t i = 1, j = 0; i < m; i++) {
        int64_t bit = m >> 1;
        for (; j & bit; bit >>= 1) j ^= bit;
        j ^= bit;
        if (i < j) {
            cplx t = x[i];
            x[i] = x[j], x[j] = t;
        }
    }
    for (int64_t len = 2; len <= m; len <<= 1) {
        int64_t half = len >> 1, stride = m / len;
        for (int64_t i0 = 0; i0 < m; i0 += len) /* block by block: contiguous memory */
            for (int64_t j = 0; j < half; j++) {
                cplx w = pl->w[j * stride], *a = x + i0 + j, *b = a + half;
                double tr = b->re * w.re - b->im * w.im, ti = b->re * w.im + b->im * w.re;
                b->re = a->re - tr, b->im = a->im - ti;
                a->re += tr, a->im += ti;
            }
    }
}

/* In place, length n; 0 = ok. */
static int dft(cplx *x, int64_t n) {
    fft_plan pl;
    int st = plan_fft(&pl, n);
    if (st < 0) return -1;
    if (st == 0) {
        cplx *y = malloc((size_t)n * sizeof(cplx));
        if (!y) {
            free(pl.w);
            return -1;
        }
        fft_rec(&pl, x, y, n, 1, 0);
        memcpy(x, y, (size_t)n * sizeof(cplx));
        free(y), free(pl.w);
        return 0;
    }
    /* Bluestein: X_t = c_t sum_k (x_k c_k) conj(c_{t-k}), c_j = exp(-i pi j^2 / n) */
    int64_t m = 1;
    while (m < 2 * n - 1) m <<= 1;
    cplx *a = calloc((size_t)m, sizeof(cplx)), *h = calloc((size_t)m, sizeof(cplx));
    cplx *c = malloc((size_t)n * sizeof(cplx));
    fft_plan pm;
    if (!a || !h || !c || plan_fft(&pm, m) != 0) {
        free(a), free(h), free(c);
        return -1;
    }
    for (int64_t j = 0; j < n; j++) { /* j^2 reduced mod 2n before the angle */
        int64_t q = (j * j) % (2 * n);
        double ang = PI * (double)q / (double)n;
        c[j].re = cos(ang), c[j].im = -sin(ang);
    }
    for (int64_t k = 0; k < n; k++) {
        a[k].re = x[k].re * c[k].re - x[k].im * c[k].im;
        a[k].im = x[k].re * c[k].im + x[k].im * c[k].re;
    }
    h[0].re = c[0].re, h[0].im = -c[0].im;
    for (int64_t j = 1; j < n; j++) {
        h[j].re = h[m - j].re = c[j].re;
        h[j].im = h[m - j].im = -c[j].im;
    }
    fft_pow2(&pm, a, m);
    fft_pow2(&pm, h, m);
    for (int64_t i = 0; i < m; i++) { /* the product, conjugated: the inverse by the forward */
        double r = a[i].re * h[i].re - a[i].im * h[i].im;
        double s = a[i].re * h[i].im + a[i].im * h[i].re;
        a[i].re = r, a[i].im = -s;
    }
    fft_pow2(&pm, a, m);
    for (int64_t t = 0; t < n; t++) { /* conv_t = conj(a_t) / m; X_t = c_t conv_t */
        double r = a[t].re / (double)m, s = -a[t].im / (double)m;
        x[t].re = r * c[t].re - s * c[t].im;
        x[t].im = r * c[t].im + s * c[t].re;
    }
    free(a), free(h), free(c), free(pm.w);
    return 0;
}

/* Two real signals at once (waves._synthesise): out_a[t] = Re sum_k a_k exp(-i 2 pi k t/n),
 * the same for b, for coefficients at the bins k = 1 .. K (K < n / 2), through one DFT of
 * the Hermitian extensions A + i B. out_b may be NULL. */
/* out_a / out_b in double, or (out_a NULL) fout_a / fout_b rounded to float */
static int synthesise2(const double *a_re, const double *a_im, const double *b_re,
                       const double *b_im, int64_t K, int64_t n, double *out_a, double *out_b,
                       float *fout_a, float *fout_b, int64_t stride) {
    cplx *d = calloc((size_t)n, sizeof(cplx));
    if (!d) return -1;
    for (int64_t k = 1; k <= K; k++) {
        double ar = 0.5 * a_re[k - 1], ai = 0.5 * a_im[k - 1];
        double br = b_re ? 0.5 * b_re[k - 1] : 0.0, bi = b_re ? 0.5 * b_im[k - 1] : 0.0;
        /* D_k = A_k + i B_k with A_k = a_k / 2, A_{n-k} = conj(a_k) / 2 (the same for B) */
        d[k].re += ar - bi, d[k].im += ai + br;
        d[n - k].re += ar + bi, d[n - k].im += -ai + br;
    }
    int bad = dft(d, n);
    if (!bad && out_a)
        for (int64_t t = 0; t < n; t++) {
            out_a[t * stride] = d[t].re;
            if (out_b) out_b[t * stride] = d[t].im;
        }
    else if (!bad)
        for (int64_t t = 0; t < n; t++) {
            fout_a[t * stride] = (float)d[t].re;
            if (fout_b) fout_b[t * stride] = (float)d[t].im;
        }
    free(d);
    return bad;
}

/* ------------------------------------------------------------------ waves */
/* waves.standard_normals: splitmix64 uniforms in (0, 1] and Box-Muller */
static uint64_t splitmix64(uint64_t seed, uint64_t i) {
    uint64_t z = seed + i * 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static void standard_normals(uint64_t seed, int64_t count, double *out) {
    for (int64_t j = 0; 2 * j < count; j++) {
        double u1 = (double)((splitmix64(seed, 2 * j + 1) >> 11) + 1) * 0x1p-53;
        double u2 = (double)((splitmix64(seed, 2 * j + 2) >> 11) + 1) * 0x1p-53;
        double r = sqrt(-2.0 * log(u1)), a = (2.0 * PI) * u2;
        out[2 * j] = r * cos(a);
        if (2 * j + 1 < count) out[2 * j + 1] = r * sin(a);
    }
}

/* waves.jonswap_shape at one frequency */
static double jonswap_shape(double w, double hs, double tp, double gamma) {
    if (!(w > 0.0)) return 0.0;
    double wp = 2.0 * PI / tp;
    double sigma = w <= wp ? 0.07 : 0.09;
    double peak = pow(gamma, exp(-pow(w - wp, 2) / (2.0 * pow(sigma, 2) * pow(wp, 2))));
    return (5.0 / 16.0) * pow(hs, 2) * pow(wp, 4) * pow(w, -5) * exp(-1.25 * pow(wp / w, 4)) * peak;
}

/* np.interp(x, [0, omega_db], [0, f], right=0) */
static double interp(double x, const double *xp, const double *fp, int64_t nw, int64_t col) {
    if (x > xp[nw - 1]) return 0.0;
    if (x == xp[nw - 1]) return fp[(nw - 1) * 6 + col];
    double x0 = 0.0, f0 = 0.0;
    for (int64_t j = 0; j < nw; j++) {
        double x1 = xp[j], f1 = fp[j * 6 + col];
        if (x < x1) {
            double slope = (f1 - f0) / (x1 - x0);
            return slope * (x - x0) + f0;
        }
        x0 = x1, f0 = f1;
    }
    return 0.0;
}

static void free_record(platform *p) {
    free(p->elevation), free(p->excitation), free(p->kin);
    p->elevation = p->excitation = NULL;
    p->kin = NULL;
}

/* waves.realise (and drag.wave_kinematics): eta, F_exc and the drag's particle velocities */
static int realise(awe_instance *c, platform *p) {
    double *r = c->r;
    double t_rec = awe_is_null(c, VR_waves_record_length_s) ? DEFAULT_RECORD_S
                                                            : r[VR_waves_record_length_s];
    double dt = p->dt;
    int64_t n = (int64_t)rint(t_rec / dt);
    if (n < 4) {
        awe_fail(c, "invalid parameters: wave record of %g s is too short for dt = %g s", t_rec, dt);
        return -1;
    }
    n += n % 2;
    double dw = 2.0 * PI / ((double)n * dt);
    double w_max = r[VR_waves_max_frequency_rad_s];
    if (p->omega_db[p->nw - 1] < w_max) w_max = p->omega_db[p->nw - 1];
    if (PI / dt * 0.999 < w_max) w_max = PI / dt * 0.999;
    int64_t K = (int64_t)(w_max / dw);
    double hs = r[VR_waves_significant_height_m], tp = r[VR_waves_peak_period_s];
    double gamma = r[VR_waves_gamma];
    /* waves.jonswap: normalised over the band (dw / 2, w_max + dw / 2), trapezoidal rule */
    double lo = dw * 0.5, hi = w_max + dw * 0.5, step = (hi - lo) / (N_QUAD - 1), m0 = 0.0;
    double x0 = lo, y0 = jonswap_shape(lo, hs, tp, gamma);
    for (int i = 1; i < N_QUAD; i++) {
        double x1 = i == N_QUAD - 1 ? hi : (double)i * step + lo;
        double y1 = jonswap_shape(x1, hs, tp, gamma);
        m0 += (x1 - x0) * (y1 + y0) / 2.0;
        x0 = x1, y0 = y1;
    }
    double cnorm = pow(hs / 4.0, 2) / m0;
    int64_t nk = K > 0 ? K : 1;
    double *zr = calloc((size_t)nk, sizeof(double)), *zi = calloc((size_t)nk, sizeof(double));
    double *normals = malloc((size_t)(2 * nk) * sizeof(double));
    double *fr = malloc((size_t)nk * sizeof(double)), *fi = malloc((size_t)nk * sizeof(double));
    double *gr = malloc((size_t)nk * sizeof(double)), *gi = malloc((size_t)nk * sizeof(double));
    free_record(p);
    int64_t ncol = p->viscous ? p->n_depth : 0;
    p->elevation = calloc((size_t)n, sizeof(double));
    p->excitation = calloc((size_t)n * 6, sizeof(double));
    p->kin = calloc((size_t)n * (ncol > 0 ? ncol : 1), sizeof(float));
    int bad = !zr || !zi || !normals || !fr || !fi || !gr || !gi || !p->elevation ||
              !p->excitation || !p->kin;
    if (!bad && K > 0) {
        standard_normals((uint64_t)r[VR_waves_seed], 2 * K, normals);
        int enabled = r[VR_waves_enabled] != 0.0;
        for (int64_t k = 0; k < K; k++) {
            double w = (double)(k + 1) * dw;
            double sd = sqrt(cnorm * jonswap_shape(w, hs, tp, gamma) * dw);
            zr[k] = enabled ? normals[k] * sd : 0.0;
            zi[k] = enabled ? normals[K + k] * sd : 0.0;
        }
        /* the elevation, then the excitation two DOF at a time: F_j = Re sum X_j Z e^{..} */
        bad = synthesise2(zr, zi, NULL, NULL, K, n, p->elevation, NULL, NULL, NULL, 1);
        for (int j = 0; j < 6 && !bad; j += 2) {
            for (int64_t k = 0; k < K; k++) {
                double w = (double)(k + 1) * dw;
                double xr = interp(w, p->omega_db, p->x_re, p->nw, j);
                double xi = interp(w, p->omega_db, p->x_im, p->nw, j);
                fr[k] = xr * zr[k] - xi * zi[k], fi[k] = xr * zi[k] + xi * zr[k];
                xr = interp(w, p->omega_db, p->x_re, p->nw, j + 1);
                xi = interp(w, p->omega_db, p->x_im, p->nw, j + 1);
                gr[k] = xr * zr[k] - xi * zi[k], gi[k] = xr * zi[k] + xi * zr[k];
            }
            bad = synthesise2(fr, fi, gr, gi, K, n, p->excitation + j, p->excitation + j + 1, NULL,
                              NULL, 6);
        }
        /* drag.wave_kinematics: u = Re(omega Z e^{kz} ..) at the strips, w = Re(-i omega Z
         * e^{kz} ..) at the keel (the last depth), deep water k = omega^2 / g */
        if (p->viscous && p->kinematics) {
            int64_t ns = p->n_depth - 1;
            for (int64_t j = 0; j <= ns && !bad; j += 2) {
                int64_t j2 = j + 1 <= ns ? j + 1 : -1;
                for (int64_t k = 0; k < K; k++) {
                    double w = (double)(k + 1) * dw;
                    double d1 = exp(w * w / p->g * p->depth[j]);
                    if (j == ns) { /* keel: the vertical velocity -i omega Z e^{kz} */
                        fr[k] = w * zi[k] * d1, fi[k] = -w * zr[k] * d1;
                    } else {
                        fr[k] = w * zr[k] * d1, fi[k] = w * zi[k] * d1;
                    }
                    if (j2 >= 0) {
                        double d2 = exp(w * w / p->g * p->depth[j2]);
                        if (j2 == ns)
                            gr[k] = w * zi[k] * d2, gi[k] = -w * zr[k] * d2;
                        else
                            gr[k] = w * zr[k] * d2, gi[k] = w * zi[k] * d2;
                    }
                }
                bad = synthesise2(fr, fi, j2 >= 0 ? gr : NULL, gi, K, n, NULL, NULL, p->kin + j,
                                  j2 >= 0 ? p->kin + j2 : NULL, ncol);
            }
        }
    }
    free(zr), free(zi), free(normals), free(fr), free(fi), free(gr), free(gi);
    if (bad) {
        awe_fail(c, "out of memory realising a wave record of %lld samples", (long long)n);
        return -1;
    }
    p->n_rec = n;
    return 0;
}

/* ------------------------------------------------------------------ the step */
/* kernel.generalised_tether_force */
static void generalised_force(const platform *p, const double *x, const double *f, double *u) {
    double px = p->p_ok[0], py = p->p_ok[1], pz = p->p_ok[2], lx, ly, lz;
    if (p->follows) {
        lx = px + x[4] * pz - x[5] * py;
        ly = py + x[5] * px - x[3] * pz;
        lz = pz + x[3] * py - x[4] * px;
    } else {
        lx = px, ly = py, lz = pz;
    }
    u[0] = f[0], u[1] = f[1], u[2] = f[2];
    u[3] = ly * f[2] - lz * f[1];
    u[4] = lz * f[0] - lx * f[2];
    u[5] = lx * f[1] - ly * f[0];
}

/* kernel.drag_force */
static void drag_force(const platform *p, const double *x, const float *kin, double *out) {
    const double *drag = p->drag;
    int64_t ns = (int64_t)drag[D_NS], nk = (int64_t)drag[D_NK];
    double c = drag[D_COS], s = drag[D_SIN];
    double vx = x[6], vy = x[7], vz = x[8], wx = x[9], wy = x[10];
    double fx = 0, fy = 0, fz = 0, mx = 0, my = 0;
    int64_t z0 = D_DATA, c0 = D_DATA + ns;
    for (int64_t j = 0; j < ns; j++) {
        double z = drag[z0 + j], uw = kin ? kin[j] : 0.0;
        double ux = vx + wy * z - c * uw, uy = vy - wx * z - s * uw;
        double q = -drag[c0 + j] * sqrt(ux * ux + uy * uy);
        fx += q * ux;
        fy += q * uy;
        mx -= z * q * uy;
        my += z * q * ux;
    }
    int64_t xo = c0 + ns, yo = c0 + ns + nk, ko = c0 + ns + 2 * nk;
    double ww = kin ? kin[ns] : 0.0;
    for (int64_t i = 0; i < nk; i++) {
        double px = drag[xo + i], py = drag[yo + i];
        double w = vz + wx * py - wy * px - ww;
        double f = -drag[ko + i] * fabs(w) * w;
        fz += f;
        mx += py * f;
        my -= px * f;
    }
    out[0] = fx, out[1] = fy, out[2] = fz, out[3] = mx, out[4] = my, out[5] = 0.0;
}

/* kernel.write_exit_state, into the outputs */
static void write_outputs(const platform *p, double *r) {
    const double *x = p->x, *po = p->p_ok;
    if (p->follows) {
        double rx = x[3], ry = x[4], rz = x[5], wx = x[9], wy = x[10], wz = x[11];
        r[VR_exit_point_x] = x[0] + po[0] + ry * po[2] - rz * po[1];
        r[VR_exit_point_y] = x[1] + po[1] + rz * po[0] - rx * po[2];
        r[VR_exit_point_z] = x[2] + po[2] + rx * po[1] - ry * po[0];
        r[VR_exit_point_vx] = x[6] + wy * po[2] - wz * po[1];
        r[VR_exit_point_vy] = x[7] + wz * po[0] - wx * po[2];
        r[VR_exit_point_vz] = x[8] + wx * po[1] - wy * po[0];
    } else {
        r[VR_exit_point_x] = x[0] + po[0];
        r[VR_exit_point_y] = x[1] + po[1];
        r[VR_exit_point_z] = x[2] + po[2];
        r[VR_exit_point_vx] = x[6];
        r[VR_exit_point_vy] = x[7];
        r[VR_exit_point_vz] = x[8];
    }
    for (int i = 0; i < 12; i++) r[VR_platform_surge + i] = x[i]; /* nu, nu' (ports: contiguous) */
    /* kernel.mooring_force: -(K_m nu + B_m nu')[0:3], the same order of the sum */
    for (int i = 0; i < 3; i++) {
        double s = 0.0;
        for (int j = 0; j < 12; j++) s += p->moor[12 * i + j] * x[j];
        r[VR_mooring_force_x + i] = -s; /* (ports: contiguous) */
    }
    int64_t j = p->k % p->n_rec;
    r[VR_wave_elevation] = p->elevation[j];
    for (int i = 0; i < 6; i++) r[VR_wave_excitation_surge + i] = p->excitation[6 * j + i];
}

/* ------------------------------------------------------------------ unit interface */
void unit_free(void *u) {
    platform *p = u;
    if (!p) return;
    free(p->phi), free(p->g_a), free(p->g0), free(p->g_b), free(p->m), free(p->in);
    free(p->omega_db), free(p->x_re), free(p->x_im), free(p->drag), free(p->depth);
    free(p->moor);
    free_record(p);
    free(p->x), free(p->work), free(p->fd), free(p->params);
    free(p);
}

void *unit_new(awe_instance *c) {
    platform *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    if (read_resources(c, p) != 0) {
        unit_free(p);
        return NULL;
    }
    int64_t n = p->n, w = n + 18;
    p->m = malloc((size_t)(n * w) * sizeof(double));
    p->in = malloc((size_t)w * sizeof(double));
    if (!p->m || !p->in) {
        unit_free(p);
        return NULL;
    }
    for (int64_t i = 0; i < n; i++) {
        memcpy(p->m + w * i, p->phi + n * i, (size_t)n * sizeof(double));
        for (int j = 0; j < 6; j++) {
            p->m[w * i + n + j] = p->g0[6 * i + j];
            p->m[w * i + n + 6 + j] = p->g_b[6 * i + j];
            p->m[w * i + n + 12 + j] = p->g_a[6 * i + j];
        }
    }
    p->x = calloc((size_t)p->n, sizeof(double));
    p->work = calloc((size_t)p->n, sizeof(double));
    p->fd = calloc(6, sizeof(double));
    p->params = calloc(AWE_NV, sizeof(double));
    if (!p->x || !p->work || !p->fd || !p->params) {
        unit_free(p);
        return NULL;
    }
    return p;
}

int unit_setup(awe_instance *c) {
    platform *p = c->unit;
    double *r = c->r;
    if (c->t0 != 0.0) {
        awe_fail(c, "the platform unit starts at t = 0 (got start time %.17g)", c->t0);
        return -1;
    }
    if (awe_check_parameters(c) != 0) return -1;
    if (!(r[VR_simulation_duration_s] > 0.0)) {
        awe_fail(c, "invalid parameters: simulation.duration_s = %.17g: expected a value > 0 s",
                 r[VR_simulation_duration_s]);
        return -1;
    }
    /* parameters.WaveParameters.__post_init__: the breaking limit of the steepness */
    double tp = r[VR_waves_peak_period_s];
    double wavelength = GRAVITY_STEEPNESS * pow(tp, 2) / (2.0 * PI);
    double steepness = r[VR_waves_significant_height_m] / wavelength;
    if (r[VR_waves_enabled] != 0.0 && steepness > BREAKING_STEEPNESS) {
        awe_fail(c, "invalid parameters: waves: significant_height_m = %.17g m at peak_period_s = "
                 "%.17g s is a steepness Hs / lambda_p = %.3g, beyond the breaking limit %.3g of "
                 "waves", r[VR_waves_significant_height_m], tp, steepness, BREAKING_STEEPNESS);
        return -1;
    }
    p->p_ok[0] = r[VR_platform_exit_point_m_0];
    p->p_ok[1] = r[VR_platform_exit_point_m_1];
    p->p_ok[2] = r[VR_platform_exit_point_m_2];
    p->follows = r[VR_platform_exit_point_follows_rotation] != 0.0;
    /* the wave record is realised again only if a parameter changed since the last time
     * (the initialisation may set up the unit more than once) */
    int same = p->built;
    for (int i = 0; i < AWE_NV && same; i++)
        if (AWE_VARS[i].kind == AWE_PARAM && memcmp(&r[i], &p->params[i], sizeof(double)))
            same = 0;
    if (!same && realise(c, p) != 0) return -1;
    double t_rec = awe_is_null(c, VR_waves_record_length_s) ? DEFAULT_RECORD_S
                                                            : r[VR_waves_record_length_s];
    if (!same && r[VR_waves_enabled] != 0.0 && r[VR_simulation_duration_s] > t_rec)
        awe_log(c, fmi2Warning, "%s: the run (%g s) is longer than its wave record (%g s): the "
                "sea state repeats every %g s (set waves.record_length_s for a longer record)",
                AWE_MODEL_NAME, r[VR_simulation_duration_s], t_rec, t_rec);
    memset(p->x, 0, (size_t)p->n * sizeof(double));
    p->k = 0;
    p->warned_h_ns = 0;
    memcpy(p->params, r, AWE_NV * sizeof(double));
    p->built = 1;
    write_outputs(p, r);
    return 0;
}

void unit_refresh(awe_instance *c) { (void)c; /* no direct feedthrough */ }

/* One internal step s' = [Phi | G_0 | G_b | G_a] [s; f_0; f_1; fd] (the matrix `m`, rows
 * of n + 18, built at instantiation), four rows at a time, each sum in four interleaved
 * partial sums (a fixed order, vectorisable; it rounds differently from the kernel's single
 * sum by a few units in the last place). Compiled for AVX2 and for plain x86-64, chosen
 * when the library is loaded. */
#if defined(__GNUC__)
typedef double v4d __attribute__((vector_size(32)));
static inline v4d load4(const double *x) {
    v4d v;
    memcpy(&v, x, sizeof v);
    return v;
}
#endif
#if defined(__GNUC__) && defined(__x86_64__) && defined(__linux__)
__attribute__((target_clones("avx2", "default")))
#endif
static void step_states(const platform *p, const double *in, double *nxt) {
    const int64_t n = p->n, w = n + 18, w4 = w - w % 4;
    int64_t i = 0;
#if defined(__GNUC__)
    for (; i + 4 <= n; i += 4) {
        const double *r0 = p->m + w * i, *r1 = r0 + w, *r2 = r1 + w, *r3 = r2 + w;
        v4d a0 = {0, 0, 0, 0}, a1 = a0, a2 = a0, a3 = a0;
        for (int64_t j = 0; j < w4; j += 4) {
            v4d x = load4(in + j);
            a0 += load4(r0 + j) * x;
            a1 += load4(r1 + j) * x;
            a2 += load4(r2 + j) * x;
            a3 += load4(r3 + j) * x;
        }
        double t0 = 0, t1 = 0, t2 = 0, t3 = 0;
        for (int64_t j = w4; j < w; j++) {
            t0 += r0[j] * in[j], t1 += r1[j] * in[j], t2 += r2[j] * in[j], t3 += r3[j] * in[j];
        }
        nxt[i] = ((a0[0] + a0[2]) + (a0[1] + a0[3])) + t0;
        nxt[i + 1] = ((a1[0] + a1[2]) + (a1[1] + a1[3])) + t1;
        nxt[i + 2] = ((a2[0] + a2[2]) + (a2[1] + a2[3])) + t2;
        nxt[i + 3] = ((a3[0] + a3[2]) + (a3[1] + a3[3])) + t3;
    }
#else
    (void)w4;
#endif
    for (; i < n; i++) {
        const double *r = p->m + w * i;
        double t = 0.0;
        for (int64_t j = 0; j < w; j++) t += r[j] * in[j];
        nxt[i] = t;
    }
}

/* cummins.CumminsModel.step: n internal steps s_{k+1} = Phi s_k + G_a (u + F_d(s_k)) +
 * G_0 f_k + G_b f_{k+1} (kernel.advance_viscous; without drag the same sum as
 * kernel.advance's [Phi^n | Gamma_n] in one product) */
fmi2Status unit_step(awe_instance *c, double t, double h) {
    platform *p = c->unit;
    double ratio = h / p->dt;
    double nr = rint(ratio);
    int64_t n_int = (int64_t)nr;
    double tol = 1e-9 * (ratio > 1.0 ? ratio : 1.0);
    if (n_int < 1 || fabs(ratio - nr) > tol) {
        if (n_int < 1) n_int = 1;
        int64_t h_ns = (int64_t)llrint(h * 1e9);
        if (h_ns != p->warned_h_ns) {
            p->warned_h_ns = h_ns;
            awe_log(c, fmi2Warning, "caller step %.6g s is not a multiple of the internal step "
                    "%.6g s; using %lld internal steps", h, p->dt, (long long)n_int);
        }
    }
    (void)t;
    double u[6], fd[6];
    double force[3] = {c->r[VR_tether_force_x], c->r[VR_tether_force_y], c->r[VR_tether_force_z]};
    generalised_force(p, p->x, force, u);
    double *cur = p->x, *nxt = p->work;
    int64_t ncol = p->n_depth;
    for (int64_t s = 0; s < n_int; s++) {
        int64_t kk = p->k + s;
        const double *f0 = p->excitation + 6 * (kk % p->n_rec);
        const double *f1 = p->excitation + 6 * ((kk + 1) % p->n_rec);
        if (p->viscous) {
            drag_force(p, cur, p->kinematics ? p->kin + ncol * (kk % p->n_rec) : NULL, fd);
            for (int j = 0; j < 6; j++) fd[j] += u[j];
        } else {
            for (int j = 0; j < 6; j++) fd[j] = u[j];
        }
        double *in = p->in;
        memcpy(in, cur, (size_t)p->n * sizeof(double));
        for (int j = 0; j < 6; j++) in[p->n + j] = f0[j], in[p->n + 6 + j] = f1[j];
        for (int j = 0; j < 6; j++) in[p->n + 12 + j] = fd[j];
        step_states(p, in, nxt);
        double *tmp = cur;
        cur = nxt, nxt = tmp;
    }
    p->x = cur, p->work = nxt;
    p->k += n_int;
    write_outputs(p, c->r);
    return fmi2OK;
}

/* the dynamic state: k, the warning memo, x (n), then the parameters of the set-up (to
 * refuse a state of an instance with another wave record) */
size_t unit_state_size(awe_instance *c) {
    platform *p = c->unit;
    return 3 * sizeof(int64_t) + (size_t)p->n * sizeof(double) + AWE_NV * sizeof(double);
}

void unit_state_save(awe_instance *c, char *dst) {
    platform *p = c->unit;
    int64_t head[3] = {p->built, p->k, p->warned_h_ns};
    memcpy(dst, head, sizeof head);
    memcpy(dst + sizeof head, p->x, (size_t)p->n * sizeof(double));
    memcpy(dst + sizeof head + (size_t)p->n * sizeof(double), p->params, AWE_NV * sizeof(double));
}

int unit_state_load(awe_instance *c, const char *src, size_t size) {
    platform *p = c->unit;
    if (size != unit_state_size(c)) return -1;
    int64_t head[3];
    memcpy(head, src, sizeof head);
    const double *params = (const double *)(src + sizeof head + (size_t)p->n * sizeof(double));
    if (head[0]) {
        /* the glue has restored the parameter values: a fresh instance realises its waves */
        if (!p->built && unit_setup(c) != 0) return -1;
        for (int i = 0; i < AWE_NV; i++)
            if (AWE_VARS[i].kind == AWE_PARAM && memcmp(&params[i], &p->params[i], sizeof(double)))
                return -1;
        memcpy(p->x, src + sizeof head, (size_t)p->n * sizeof(double));
    }
    p->built = (int)head[0];
    p->k = head[1];
    p->warned_h_ns = head[2];
    return 0;
}
