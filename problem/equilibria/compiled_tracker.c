/* The hand-written path tracker of problem/equilibria/compiled_tracker.py. It is compiled after
   a block the module writes for the system (program_source): the #defines M (equations), NC
   (cables), FIRST_LENGTH (row of cable 0's length equation), FIRST_TENSION (column of cable 0's
   tension) and CONVERGED (a Newton correction below this, relative to |y|, leaves nothing but
   rounding for the next: the final iterations and the polish stop there) and FORM_ROW_COUNT,
   and the system's quadratic forms Q_e (symmetric) by their nonzero rows (form_tables): form e's
   rows are r = FORM_ROWS[e] .. FORM_ROWS[e + 1] - 1, row r is that of unknown ROW_UNKNOWN[r], and
   products(yr, yi, ur, ui) sets ur[r] + i ui[r] to that row of Q_e times y = yr + i yi. */
#include <complex.h>
#include <float.h>
#include <math.h>
#include <string.h>

#define W (M + 1)   /* homogeneous unknowns y = (x, h) */

typedef double complex cplx;

/* Subnormal numbers (below ~1e-308; start roots hold some where a coordinate is zero) cost
   ~100 cycles an operation on x86; on unit-norm points they are zeros, so the entry points
   flush them to zero (FTZ and DAZ) and restore the caller's floating-point mode on return. */
#if defined(__SSE2__)
#include <xmmintrin.h>
#define FLUSH_SUBNORMALS unsigned int saved_mode = _mm_getcsr(); _mm_setcsr(saved_mode | 0x8040);
#define RESTORE_MODE _mm_setcsr(saved_mode);
#else
#define FLUSH_SUBNORMALS
#define RESTORE_MODE
#endif

/* TrackSettings, in the order of the caller's array */
typedef struct {
    double initial_step, max_step, min_step, predictor_tolerance, corrector_tolerance, contraction;
    double final_iterations, max_iterations, max_steps;
} settings;

/* One path: its parameters p(s) = p0 + s dp and taut cables (1.0 taut, 0.0 slack), and the
   order in which its linear systems are eliminated: equation row[i] and unknown col[j] of the
   path's system sit at (i, j). The slack cables come first, each row t_c = 0 (a unit row) with
   its own column, so they are eliminated without any arithmetic on the matrix; then the other
   tensions, which only the balance rows and the chart row hold (the other rows are skipped as
   zeros), then pose and h. The chart row is last, and so is h: the leading M x M block is the
   affine system. */
typedef struct {
    const cplx *p0;
    cplx dp[NC];
    const double *taut;
    int row[W], col[W], slack;
    int at_row[W], at_col[W]; /* the position of equation e and of unknown u: row[at_row[e]] = e */
} path;

static void set_up(path *pa, const cplx *p0, const cplx *p1, const double *taut) {
    int r = 0, c = 0;
    pa->p0 = p0;
    pa->taut = taut;
    for (int i = 0; i < NC; ++i) {
        pa->dp[i] = p1 ? p1[i] - p0[i] : 0.0;
        if (taut[i] == 0.0) pa->row[r++] = FIRST_LENGTH + i, pa->col[c++] = FIRST_TENSION + i;
    }
    pa->slack = r;
    for (int e = 0; e < M; ++e)
        if (!(e >= FIRST_LENGTH && e < FIRST_LENGTH + NC && taut[e - FIRST_LENGTH] == 0.0)) pa->row[r++] = e;
    for (int i = 0; i < NC; ++i)
        if (taut[i] != 0.0) pa->col[c++] = FIRST_TENSION + i;
    for (int u = 0; u < FIRST_TENSION; ++u) pa->col[c++] = u;
    pa->col[c] = M;
    pa->row[r] = M;
    for (int i = 0; i < W; ++i) pa->at_row[pa->row[i]] = i, pa->at_col[pa->col[i]] = i;
}

/* A W x W complex matrix as separate real and imaginary parts (rows contiguous, so the
   elimination's inner loops run over plain doubles), and up to 2 complex right-hand sides. */
typedef struct {
    double re[W][W], im[W][W];
} matrix;
typedef struct {
    double re[W][2], im[W][2];
} columns;

/* 1 / (re + i im): one division where the squares can neither overflow nor underflow, else
   scaled first */
static cplx reciprocal(double re, double im) {
    double a = fabs(re), b = fabs(im), size = a > b ? a : b; /* fmax is a library call */
    if (size > 1e-150 && size < 1e150) {
        double t = 1.0 / (re * re + im * im);
        return CMPLX(re * t, -im * t);
    }
    double scale = 1.0 / size, x = re * scale, z = im * scale, t = scale / (x * x + z * z);
    return CMPLX(x * t, -z * t);
}

/* The cable whose length row equation e is, or -1 */
static inline int length_cable(int e) {
    int cable = e - FIRST_LENGTH;
    return cable >= 0 && cable < NC ? cable : -1;
}

/* The value of equation e, a form's row (not a slack cable's), at y with u = Q_e y from
   products: y . u, less p h^2 for a length row (p = pr + i pi). Where a_re is given, the row's
   gradient 2 u goes there and to a_im, in the path's column order (at_col); where bound is, the
   sum of the magnitudes of the value's last terms (at_rounding's scale of its rounding). Inlined,
   so each caller gets the loop it needs. */
static inline cplx form_row(int e, const double *yr, const double *yi, const double *ur, const double *ui,
                            double pr, double pi, const int *at_col, double *a_re, double *a_im, double *bound) {
    double fr = 0.0, fi = 0.0, size = 0.0;
    for (int r = FORM_ROWS[e]; r < FORM_ROWS[e + 1]; ++r) {
        int v = ROW_UNKNOWN[r];
        double tr = yr[v] * ur[r] - yi[v] * ui[r], ti = yr[v] * ui[r] + yi[v] * ur[r];
        if (a_re) a_re[at_col[v]] = 2.0 * ur[r], a_im[at_col[v]] = 2.0 * ui[r];
        fr += tr, fi += ti;
        if (bound) size += fabs(tr) + fabs(ti);
    }
    if (length_cable(e) >= 0) {
        double h2r = yr[M] * yr[M] - yi[M] * yi[M], h2i = 2.0 * yr[M] * yi[M];
        double tr = pr * h2r - pi * h2i, ti = pr * h2i + pi * h2r;
        fr -= tr, fi -= ti;
        if (bound) size += fabs(tr) + fabs(ti);
    }
    if (bound) *bound = size;
    return CMPLX(fr, fi);
}

/* The homotopy's matrix and right-hand sides at (y, s) in the path's order: [dF/dy; chart]
   and [F, dF/ds; chart . y - 1, 0] (chart NULL: the affine system, its last row and column
   unused). A taut cable's row is y^T Q_e y - p h^2 with p = p0 + s dp: its gradient is
   2 Q_e y - 2 p h e_h (Q_e symmetric, so u = Q_e y serves both) and dF/ds = -dp h^2; a slack
   cable's row is t_c; the other rows are y^T Q_e y. */
static void assemble(const path *pa, const cplx *y, double s, const cplx *chart, matrix *a, columns *b) {
    double yr[W], yi[W];
    for (int u = 0; u < W; ++u) yr[u] = creal(y[u]), yi[u] = cimag(y[u]);
    double ur[FORM_ROW_COUNT], ui[FORM_ROW_COUNT];
    products(yr, yi, ur, ui);
    memset(a, 0, sizeof *a);
    for (int i = 0; i < M; ++i) {
        int e = pa->row[i], cable = length_cable(e);
        double *a_re = a->re[i], *a_im = a->im[i], pr = 0.0, pi = 0.0, dr = 0.0, di = 0.0;
        if (cable >= 0 && pa->taut[cable] == 0.0) {
            int t = FIRST_TENSION + cable;
            a_re[pa->at_col[t]] = 1.0;
            b->re[i][0] = yr[t], b->im[i][0] = yi[t];
            b->re[i][1] = b->im[i][1] = 0.0;
            continue;
        }
        if (cable >= 0)
            pr = creal(pa->p0[cable]) + s * creal(pa->dp[cable]), pi = cimag(pa->p0[cable]) + s * cimag(pa->dp[cable]);
        cplx value = form_row(e, yr, yi, ur, ui, pr, pi, pa->at_col, a_re, a_im, NULL);
        if (cable >= 0) {
            double hr = yr[M], hi = yi[M], h2r = hr * hr - hi * hi, h2i = 2.0 * hr * hi;
            int j = pa->at_col[M];
            a_re[j] -= 2.0 * (pr * hr - pi * hi), a_im[j] -= 2.0 * (pr * hi + pi * hr);
            dr = -(creal(pa->dp[cable]) * h2r - cimag(pa->dp[cable]) * h2i);
            di = -(creal(pa->dp[cable]) * h2i + cimag(pa->dp[cable]) * h2r);
        }
        b->re[i][0] = creal(value), b->im[i][0] = cimag(value);
        b->re[i][1] = dr, b->im[i][1] = di;
    }
    if (chart) {
        cplx dot = 0.0;
        for (int j = 0; j < W; ++j) {
            a->re[M][j] = creal(chart[pa->col[j]]);
            a->im[M][j] = cimag(chart[pa->col[j]]);
            dot += chart[j] * y[j];
        }
        b->re[M][0] = creal(dot) - 1.0, b->im[M][0] = cimag(dot);
        b->re[M][1] = b->im[M][1] = 0.0;
    }
}

/* Solve the leading size x size block of a for both columns of b, in place, by Gaussian
   elimination with partial pivoting (by |re| + |im|, as LAPACK); the first ``unit`` rows are
   unit rows e_k, eliminated as they stand. Pivoting swaps row pointers, not rows. Both columns
   are always solved: they sit side by side, so their updates pair up (the second costs little
   when only the first is wanted). An exactly zero pivot (a singular matrix) fills b with NaN,
   as the numpy tracker's solve does. */
static void solve(int size, int unit, matrix *a, columns *b) {
    double *row_re[W], *row_im[W], x_re[W][2], x_im[W][2];
    int rhs[W]; /* the right-hand side row of the pivot row k */
    cplx inverse[W];
    for (int i = 0; i < size; ++i) row_re[i] = a->re[i], row_im[i] = a->im[i], rhs[i] = i;
    for (int k = 0; k < size; ++k) {
        if (k >= unit) {
            int pivot = k;
            double largest = fabs(row_re[k][k]) + fabs(row_im[k][k]);
            for (int i = k + 1; i < size; ++i) {
                double candidate = fabs(row_re[i][k]) + fabs(row_im[i][k]);
                if (candidate > largest) pivot = i, largest = candidate;
            }
            if (largest == 0.0) {
                for (int i = 0; i < size; ++i)
                    for (int q = 0; q < 2; ++q) b->re[i][q] = b->im[i][q] = NAN;
                return;
            }
            double *t = row_re[k]; row_re[k] = row_re[pivot]; row_re[pivot] = t;
            t = row_im[k]; row_im[k] = row_im[pivot]; row_im[pivot] = t;
            int swap = rhs[k]; rhs[k] = rhs[pivot]; rhs[pivot] = swap;
        }
        inverse[k] = k < unit ? 1.0 : reciprocal(row_re[k][k], row_im[k][k]);
        double ir = creal(inverse[k]), ii = cimag(inverse[k]);
        /* rows i and k differ: restrict (and ivdep, for the loop) let the compiler vectorize
           the update without run-time overlap checks */
        const double *restrict top_re = row_re[k], *restrict top_im = row_im[k];
        const double *top_b_re = b->re[rhs[k]], *top_b_im = b->im[rhs[k]];
        for (int i = k + 1; i < size; ++i) {
            double xr = row_re[i][k], xi = row_im[i][k];
            if (xr == 0.0 && xi == 0.0) continue;
            double fr = xr * ir - xi * ii, fi = xr * ii + xi * ir;
            if (k >= unit) { /* a unit row has nothing right of its pivot */
                double *restrict update_re = row_re[i], *restrict update_im = row_im[i];
#pragma GCC ivdep
                for (int j = k + 1; j < size; ++j) {
                    double tr = top_re[j], ti = top_im[j];
                    update_re[j] -= fr * tr - fi * ti;
                    update_im[j] -= fr * ti + fi * tr;
                }
            }
            for (int q = 0; q < 2; ++q) {
                double tr = top_b_re[q], ti = top_b_im[q];
                b->re[rhs[i]][q] -= fr * tr - fi * ti;
                b->im[rhs[i]][q] -= fr * ti + fi * tr;
            }
        }
    }
    for (int i = size - 1; i >= 0; --i) {
        double tr[2] = {b->re[rhs[i]][0], b->re[rhs[i]][1]}, ti[2] = {b->im[rhs[i]][0], b->im[rhs[i]][1]};
        if (i >= unit) {
            const double *ar = row_re[i], *ai = row_im[i];
            for (int j = i + 1; j < size; ++j)
                for (int q = 0; q < 2; ++q) {
                    tr[q] -= ar[j] * x_re[j][q] - ai[j] * x_im[j][q];
                    ti[q] -= ar[j] * x_im[j][q] + ai[j] * x_re[j][q];
                }
        }
        double ir = creal(inverse[i]), ii = cimag(inverse[i]);
        for (int q = 0; q < 2; ++q) {
            x_re[i][q] = tr[q] * ir - ti[q] * ii;
            x_im[i][q] = tr[q] * ii + ti[q] * ir;
        }
    }
    memcpy(b->re, x_re, sizeof(double) * 2 * size);
    memcpy(b->im, x_im, sizeof(double) * 2 * size);
}

/* The Newton correction delta at (y, s) of H(y, s) = [F(y; p(s)); chart . y - 1] and, when
   tangent is not NULL, the tangent dy/ds there (a second right-hand side of the same solve). */
static void newton(const path *pa, const cplx *y, double s, const cplx *chart, cplx *delta, cplx *tangent) {
    matrix a;
    columns b;
    assemble(pa, y, s, chart, &a, &b);
    solve(W, pa->slack, &a, &b);
    for (int j = 0; j < W; ++j) {
        delta[pa->col[j]] = CMPLX(b.re[j][0], b.im[j][0]);
        if (tangent) tangent[pa->col[j]] = -CMPLX(b.re[j][1], b.im[j][1]);
    }
}

static double norm(const cplx *y) {
    double sum = 0.0;
    for (int u = 0; u < W; ++u) sum += creal(y[u]) * creal(y[u]) + cimag(y[u]) * cimag(y[u]);
    return sqrt(sum);
}

static void normalise(cplx *y) {
    double size = norm(y);
    for (int u = 0; u < W; ++u) y[u] /= size;
}

static void conjugate(cplx *out, const cplx *y) {
    for (int u = 0; u < W; ++u) out[u] = conj(y[u]);
}

/* the point y and tangent v moved to the chart patch . y = 1 (the same projective curve) */
static void to_patch(const cplx *patch, const cplx *y, const cplx *v, cplx *y_out, cplx *v_out) {
    cplx scale = 0.0, slope = 0.0;
    for (int u = 0; u < W; ++u) {
        scale += patch[u] * y[u];
        slope += patch[u] * v[u];
    }
    cplx inverse = reciprocal(creal(scale), cimag(scale)), shift = slope * inverse * inverse;
    for (int u = 0; u < W; ++u) {
        cplx yu = y[u], vu = v[u];
        y_out[u] = yu * inverse;
        v_out[u] = vu * inverse - yu * shift;
    }
}

/* the cubic through (0, y0, v0) and (d, y1, v1), evaluated at d + h */
static void hermite(cplx *out, const cplx *y0, const cplx *v0, const cplx *y1, const cplx *v1, double d, double h) {
    double t = 1.0 + h / d, t2 = t * t, t3 = t * t * t;
    for (int u = 0; u < W; ++u)
        out[u] = (2 * t3 - 3 * t2 + 1) * y0[u] + (t3 - 2 * t2 + t) * d * v0[u] + (-2 * t3 + 3 * t2) * y1[u]
                 + (t3 - t2) * d * v1[u];
}

/* Track one path from y (a start root) to s = 1, its first tangent dy/ds given (start_tangent)
   or solved for (NULL); y ends as the unit-norm endpoint. */
static void track_path(const settings *st, const path *pa, cplx *y, const cplx *start_tangent, double *reached,
                       long long *steps_out, unsigned char *success) {
    cplx v[W], y_prev[W], v_prev[W], guess[W], delta[W], tangent[W], patch[W];
    double s = 0.0, d_prev = 0.0, step = st->initial_step; /* d_prev 0: no history yet */
    long long steps = 0;
    int active = 1, failed = 0;
    normalise(y);
    conjugate(patch, y);
    if (start_tangent)
        memcpy(v, start_tangent, sizeof v);
    else
        newton(pa, y, 0.0, patch, delta, v);
    for (long long iteration = 0; iteration < (long long)st->max_iterations && active; ++iteration) {
        double h = fmin(step, 1.0 - s), s_new = s + h;
        int history = d_prev > 0;
        conjugate(patch, y);
        if (history)
            hermite(guess, y_prev, v_prev, y, v, d_prev, h);
        else
            for (int u = 0; u < W; ++u) guess[u] = y[u] + h * v[u];
        newton(pa, guess, s_new, patch, delta, NULL);
        for (int u = 0; u < W; ++u) guess[u] -= delta[u];
        double first = norm(delta), second = NAN, scale = norm(guess);
        /* a first correction beyond the tolerance rejects the step whatever the second, and the
           next step size depends on the first only: the second solve is skipped (about one
           iteration in six on the paper robot's paths). The verdict compares sizes relative to
           the corrected point, the first correction's once more after the second. */
        int ok = isfinite(first) && first < st->predictor_tolerance * scale;
        if (ok) {
            newton(pa, guess, s_new, patch, delta, tangent);
            for (int u = 0; u < W; ++u) guess[u] -= delta[u];
            second = norm(delta);
            scale = norm(guess);
            ok = isfinite(second) && first < st->predictor_tolerance * scale
                 && (second < st->corrector_tolerance * scale || second < st->contraction * first);
        }
        first /= scale;
        second /= scale;
        double ratio = isfinite(first) && first > 0 ? st->predictor_tolerance / first : 0.0;
        double factor = fmin(fmax(0.8 * pow(ratio, 1.0 / (history ? 4.0 : 2.0)), 0.2), 3.0);
        if (ok) {
            cplx new_patch[W];
            for (int u = 0; u < W; ++u) new_patch[u] = conj(guess[u] / scale);
            to_patch(new_patch, y, v, y_prev, v_prev);
            to_patch(new_patch, guess, tangent, y, v);
            d_prev = h;
            s = s_new >= 1.0 - 1e-14 ? 1.0 : s_new;
            steps += 1;
        }
        step = fmin(st->max_step, h * (ok ? factor : fmin(factor, 0.5)));
        if (ok && s >= 1.0)
            active = 0;
        else if (!ok && (step < st->min_step || steps >= (long long)st->max_steps))
            active = 0, failed = 1;
    }
    failed |= active;
    if (!failed)
        for (int k = 0; k < (int)st->final_iterations; ++k) {
            normalise(y);
            conjugate(patch, y);
            newton(pa, y, 1.0, patch, delta, NULL);
            for (int u = 0; u < W; ++u) y[u] -= delta[u];
            if (norm(delta) < CONVERGED * norm(y)) break;
        }
    normalise(y);
    *reached = s;
    *steps_out = steps;
    *success = (unsigned char)!failed;
}

/* count paths: y (count x W complex, starts in, unit-norm endpoints out), p0, p1 (count x NC
   complex), taut (count x NC), the first tangents (count x W complex, or NULL: solved for), the
   settings (9 doubles); per path the s reached, the accepted steps and success */
int equilibria_track(long long count, double *y, const double *p0, const double *p1, const double *taut,
                     const double *tangents, const double *config, double *reached, long long *steps,
                     unsigned char *success) {
    settings st;
    memcpy(&st, config, sizeof st);
    FLUSH_SUBNORMALS
    for (long long b = 0; b < count; ++b) {
        path pa;
        set_up(&pa, (const cplx *)p0 + b * NC, (const cplx *)p1 + b * NC, taut + b * NC);
        track_path(&st, &pa, (cplx *)y + b * W, tangents ? (const cplx *)tangents + b * W : NULL, reached + b,
                   steps + b, success + b);
    }
    RESTORE_MODE
    return 0;
}

/* F (count x M complex) and the affine Jacobians dF/dx (count x M x M complex, row-major) at
   count points x (count x M complex) for the squared lengths p (count x NC complex) with their
   taut cables (count x NC) */
int equilibria_evaluate(long long count, const double *x, const double *p, const double *taut, double *values,
                        double *jacobians) {
    FLUSH_SUBNORMALS
    for (long long b = 0; b < count; ++b) {
        path pa;
        matrix a;
        columns rhs;
        cplx y[W], *value = (cplx *)values + b * M, *out = (cplx *)jacobians + b * M * M;
        set_up(&pa, (const cplx *)p + b * NC, NULL, taut + b * NC);
        memcpy(y, (const cplx *)x + b * M, sizeof(cplx) * M);
        y[M] = 1.0;
        assemble(&pa, y, 0.0, NULL, &a, &rhs);
        for (int e = 0; e < M; ++e) {
            int i = pa.at_row[e];
            value[e] = CMPLX(rhs.re[i][0], rhs.im[i][0]);
            for (int u = 0; u < M; ++u) out[e * M + u] = CMPLX(a.re[i][pa.at_col[u]], a.im[i][pa.at_col[u]]);
        }
    }
    RESTORE_MODE
    return 0;
}

/* Whether every row of the path's system at (y, s = 0) is zero to within its rounding: |F_e| at
   most 4 eps times the sum of the magnitudes of the row's last terms (y_v (Q_e y)_v and p h^2;
   a slack row: exactly zero). A Newton correction there is rounding noise. Cancellation inside
   (Q_e y)_v makes the true rounding larger than this bound, so the test errs on the side of
   another correction. */
static int at_rounding(const path *pa, const cplx *y) {
    double yr[W], yi[W], ur[FORM_ROW_COUNT], ui[FORM_ROW_COUNT];
    for (int u = 0; u < W; ++u) yr[u] = creal(y[u]), yi[u] = cimag(y[u]);
    products(yr, yi, ur, ui);
    for (int e = 0; e < M; ++e) {
        int cable = length_cable(e);
        if (cable >= 0 && pa->taut[cable] == 0.0) {
            if (y[FIRST_TENSION + cable] != 0.0) return 0;
            continue;
        }
        double bound, pr = cable >= 0 ? creal(pa->p0[cable]) : 0.0, pi = cable >= 0 ? cimag(pa->p0[cable]) : 0.0;
        cplx value = form_row(e, yr, yi, ur, ui, pr, pi, NULL, NULL, NULL, &bound);
        if (!(fabs(creal(value)) + fabs(cimag(value)) <= 4.0 * DBL_EPSILON * bound)) return 0;
    }
    return 1;
}

/* Newton on the affine system (h = 1) of count points x (count x M complex, in place) at the
   squared lengths p (count x NC complex) with their taut cables (count x NC): iterations steps,
   or fewer once the point is a root to rounding (at_rounding) or a correction is below CONVERGED
   relative to sqrt(1 + |x|^2) */
int equilibria_polish(long long count, double *x, const double *p, const double *taut, long long iterations) {
    FLUSH_SUBNORMALS
    for (long long b = 0; b < count; ++b) {
        path pa;
        set_up(&pa, (const cplx *)p + b * NC, NULL, taut + b * NC);
        cplx *xb = (cplx *)x + b * M, y[W];
        for (long long k = 0; k < iterations; ++k) {
            matrix a;
            columns rhs;
            memcpy(y, xb, sizeof(cplx) * M);
            y[M] = 1.0;
            if (at_rounding(&pa, y)) break;
            assemble(&pa, y, 0.0, NULL, &a, &rhs);
            solve(M, pa.slack, &a, &rhs);
            double step = 0.0, size = 1.0;
            for (int j = 0; j < M; ++j) {
                cplx d = CMPLX(rhs.re[j][0], rhs.im[j][0]);
                xb[pa.col[j]] -= d;
                step += creal(d) * creal(d) + cimag(d) * cimag(d);
                size += creal(xb[pa.col[j]]) * creal(xb[pa.col[j]]) + cimag(xb[pa.col[j]]) * cimag(xb[pa.col[j]]);
            }
            if (sqrt(step) < CONVERGED * sqrt(size)) break;
        }
    }
    RESTORE_MODE
    return 0;
}
