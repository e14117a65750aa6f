/* The hand-written loop of methods/core/newton_loop.py around CasADi's generated point, Jacobian and
   QR functions, and its Python door. It is compiled after that generated code and after a block of
   #defines the module writes for the robot (program_source): NC (cables), POINT, JACOBIAN, FACTOR,
   APPLY (the generated functions' names) with their *_WORK sizes, FACTORS (the factors' doubles),
   PIVOT_TOLERANCE, CDPR_MIN_STEP, CDPR_BRANCH_FACTOR, CDPR_BRANCH_FLOOR and RESULT_FIELDS. */
#include <math.h>
#include <string.h>

#define NZ (6 + NC)

static const double MIN_STEP = CDPR_MIN_STEP;
static const double BRANCH_FACTOR = CDPR_BRANCH_FACTOR, BRANCH_FLOOR = CDPR_BRANCH_FLOOR;

/* a trial point by the point function: z (tensions clipped), Delta, admissible, z with the
   unclipped tensions and the residual there; then, once it is accepted, the next Newton step */
typedef struct {
    double z[NZ], delta, admissible, raw[NZ], r[NZ], step[6];
} point;

typedef struct {
    point end;
    double first_step[6]; /* the Newton step at the start */
    long long iterations, calls, robust_steps;
} descent;

/* the state at the projected trial pose clip(q + t d), by the generated point function */
static void evaluate(point *p, const double *q, const double *d, double t, const double *lengths) {
    double w[POINT_WORK + 1];
    const double *arg[4] = {q, d, &t, lengths};
    double *res[5] = {p->z, &p->delta, &p->admissible, p->raw, p->r};
    POINT(arg, res, 0, w, 0);
}

/* the first 6 entries of the solution x of J x = -r by Gaussian elimination with partial
   pivoting, or 0 (nothing written) when a pivot is below PIVOT_TOLERANCE times the largest entry
   of J: J is singular or too ill-conditioned for this solve to be trusted. The columns are taken
   tensions first: the length rows have zeros there, so the tension columns are eliminated
   within the 6 balance rows, and only the last 6 unknowns (the step in q) are substituted back.
   The loops have compile-time bounds and are unrolled; rows are swapped by pointer; the largest
   entry is found by one running maximum per row, independent of each other so that the unrolled
   loop updates them in parallel (a single running maximum would make all NZ * NZ comparisons
   wait on one another); -r rides along as column NZ. Every row sees the same operations as in textbook order,
   so the step has the same bits. */
#define UNROLL _Pragma("GCC unroll 16")
static int lu_step(double *step, const double *jacobian, const double *r) {
    double a[NZ][NZ + 1], row_largest[NZ] = {0.0}, largest = 0.0, x[6], *row[NZ];
    UNROLL for (int c = 0; c < NZ; ++c) { /* column-major J, taken columns f then q */
        const double *column = jacobian + (c < NC ? 6 + c : c - NC) * NZ;
        UNROLL for (int i = 0; i < NZ; ++i) {
            double size = fabs(column[i]);
            a[i][c] = column[i];
            row_largest[i] = size > row_largest[i] ? size : row_largest[i];
        }
    }
    UNROLL for (int i = 0; i < NZ; ++i) {
        largest = row_largest[i] > largest ? row_largest[i] : largest;
        a[i][NZ] = -r[i];
        row[i] = a[i];
    }
    UNROLL for (int k = 0; k < NZ; ++k) {
        int pivot = k;
        double size = fabs(row[k][k]);
        UNROLL for (int i = k + 1; i < NZ; ++i)
            if (fabs(row[i][k]) > size) { size = fabs(row[i][k]); pivot = i; }
        if (!(size > PIVOT_TOLERANCE * largest)) return 0; /* also refuses NaN */
        double *top = row[pivot];
        row[pivot] = row[k];
        row[k] = top;
        UNROLL for (int i = k + 1; i < NZ; ++i) {
            double *below = row[i];
            if (below[k] == 0.0) continue; /* the length rows in the tension columns */
            double m = below[k] / top[k];
            UNROLL for (int j = k + 1; j <= NZ; ++j) below[j] -= m * top[j];
        }
    }
    UNROLL for (int i = NZ - 1; i >= NC; --i) {
        double s = row[i][NZ];
        UNROLL for (int j = i + 1; j < NZ; ++j) s -= row[i][j] * x[j - NC];
        x[i - NC] = s / row[i][i];
    }
    memcpy(step, x, sizeof x);
    return 1;
}

/* The QR factors of the last Jacobian the LU solve refused, and the point (z with the unclipped
   tensions, on which J alone depends) they belong to: [valid, key (NZ), factors (FACTORS)]. Every
   paper-robot solve from the centre of the box meets the same singular Jacobian there, so its
   factorisation, four fifths of CasADi's solve, is done once per cache, not once per solve. */
#define CACHE (1 + NZ + FACTORS)

/* the Newton step at the accepted point p: the LU solve of the analytic Jacobian or, where that
   refuses, CasADi's QR solve of the same system (the factors from the cache when p is its point:
   the LU solve refused that J before, so neither J nor the LU is computed again) */
static void newton_step(point *p, double *cache, long long *robust_steps) {
    double jacobian[NZ * NZ], minus_r[NZ], *key = cache + 1, *factors = cache + 1 + NZ;
    if (!(cache[0] == 1.0 && memcmp(key, p->raw, sizeof p->raw) == 0)) { /* not the cached (refused) J */
        {
            double w[JACOBIAN_WORK + 1];
            const double *arg[1] = {p->raw};
            double *res[1] = {jacobian};
            JACOBIAN(arg, res, 0, w, 0);
        }
        if (lu_step(p->step, jacobian, p->r)) return;
        double w[FACTOR_WORK + 1];
        const double *arg[1] = {jacobian};
        double *res[1] = {factors};
        FACTOR(arg, res, 0, w, 0);
        memcpy(key, p->raw, sizeof p->raw);
        cache[0] = 1.0;
    }
    *robust_steps += 1;
    for (int i = 0; i < NZ; ++i) minus_r[i] = -p->r[i];
    double w[APPLY_WORK + 1];
    const double *arg[2] = {factors, minus_r};
    double *res[1] = {p->step};
    APPLY(arg, res, 0, w, 0);
}

/* damped, projected Newton from the pose start[0..5]: NewtonSolver.descend_reference, step for
   step, except that the step is only taken at points the loop goes on from (and at the start when
   first_step is wanted, for tracking) */
static void descend(descent *out, const double *start, const double *lengths, double ftol, long long cap,
                    int first_step, double *cache) {
    static const double zero[6] = {0.0};
    point spare, *cur = &out->end, *trial = &spare; /* swapped on acceptance, not copied */
    out->calls = 1;
    out->iterations = 0;
    out->robust_steps = 0;
    evaluate(cur, start, zero, 0.0, lengths);
    int going = cur->delta > ftol && cap > 0;
    if (going || first_step) {
        newton_step(cur, cache, &out->robust_steps);
        memcpy(out->first_step, cur->step, sizeof cur->step);
    }
    while (going) {
        double t = 1.0;
        for (;;) {
            evaluate(trial, cur->z, cur->step, t, lengths);
            out->calls += 1;
            if (trial->delta < cur->delta || t < MIN_STEP) break;
            t *= 0.5;
        }
        out->iterations += 1;
        if (!(trial->delta < cur->delta)) break; /* no descent even for a tiny step: stalled, keep cur */
        point *accepted = trial;
        trial = cur;
        cur = accepted;
        going = cur->delta > ftol && out->iterations < cap;
        if (going) newton_step(cur, cache, &out->robust_steps);
    }
    if (cur != &out->end) out->end = *cur;
}

static int is_root(const point *p, double ftol) { return p->delta <= ftol && p->admissible > 0; }

/* z, then delta, iterations, calls, root, starts tried, steps by the QR solve */
static void write_result(double *out, const point *p, const descent *sum, double ftol, long long starts) {
    memcpy(out, p->z, sizeof p->z);
    out[NZ] = p->delta;
    out[NZ + 1] = (double)sum->iterations;
    out[NZ + 2] = (double)sum->calls;
    out[NZ + 3] = is_root(p, ftol);
    out[NZ + 4] = (double)starts;
    out[NZ + 5] = (double)sum->robust_steps;
}

/* the starts (rows of stride doubles, pose first) in order until one reaches an admissible root;
   that one, or the best failed descent, with iterations and calls summed over the starts tried */
static void solve(double *out, const double *lengths, const double *starts, long long count,
                  long long stride, double ftol, long long cap, double *cache) {
    descent found, best, sum = {.iterations = 0};
    long long tried = 0;
    for (long long s = 0; s < count; ++s) {
        descend(&found, starts + s * stride, lengths, ftol, cap, 0, cache);
        sum.iterations += found.iterations;
        sum.calls += found.calls;
        sum.robust_steps += found.robust_steps;
        tried = s + 1;
        int root = is_root(&found.end, ftol);
        if (s == 0 || root || found.end.delta < best.end.delta) best = found;
        if (root) break;
    }
    write_result(out, &best.end, &sum, ftol, tried);
}

/* one solve; block = [ftol, iteration cap, number of starts], the lengths (NC), the result
   (NZ + RESULT_FIELDS), the caller's QR cache (CACHE; zeros the first time), then the starts (6 doubles each) */
int cdpr_solve(double *block) {
    double *lengths = block + 3, *out = lengths + NC, *cache = out + NZ + RESULT_FIELDS, *starts = cache + CACHE;
    solve(out, lengths, starts, (long long)block[2], 6, block[0], (long long)block[1], cache);
    return 0;
}

/* the doubles of cdpr_solve's QR cache */
long long cdpr_cache_size(void) { return CACHE; }

/* count solves: row k has lengths + k * NC and n_starts starts from starts + k * row_stride
   (row_stride 0: the same starts for every row), start_stride doubles apart */
int cdpr_solve_many(long long count, const double *lengths, const double *starts, long long n_starts,
                    long long row_stride, long long start_stride, double ftol, long long cap, double *results) {
    double cache[CACHE];
    cache[0] = 0.0;
    for (long long k = 0; k < count; ++k)
        solve(results + k * (NZ + RESULT_FIELDS), lengths + k * NC, starts + k * row_stride, n_starts, start_stride,
              ftol, cap, cache);
    return 0;
}

/* a sequence: step k starts from the answer of step k - 1 (step 0 from start). The first Newton
   step from the previous answer for the new lengths is the first-order prediction of the pose
   change (there r = [l(q) - lengths_k; 0] = [-dl; 0], so dq = J^-1 [dl; 0]). left[k] = 1 when step k
   reached no root, or its pose change misses that prediction by more than
   BRANCH_FACTOR |prediction| + BRANCH_FLOOR (step 0: when it reached no root) */
int cdpr_track(long long steps, const double *lengths, const double *start, double ftol, long long cap,
               double *results, unsigned char *left) {
    descent found;
    double previous[6], cache[CACHE];
    cache[0] = 0.0;
    for (long long k = 0; k < steps; ++k) {
        descend(&found, k == 0 ? start : previous, lengths + k * NC, ftol, cap, 1, cache);
        write_result(results + k * (NZ + RESULT_FIELDS), &found.end, &found, ftol, 1);
        int off_branch = !is_root(&found.end, ftol);
        if (k > 0 && !off_branch) {
            double gap = 0.0, size = 0.0;
            for (int j = 0; j < 6; ++j) {
                double miss = found.end.z[j] - previous[j] - found.first_step[j];
                gap += miss * miss;
                size += found.first_step[j] * found.first_step[j];
            }
            off_branch = !(sqrt(gap) <= BRANCH_FACTOR * sqrt(size) + BRANCH_FLOOR);
        }
        left[k] = (unsigned char)off_branch;
        memcpy(previous, found.end.z, sizeof previous);
    }
    return 0;
}

#ifdef CDPR_PYTHON
/* ---- the Python door: solve(lengths, starts, ftol, cap) as a builtin function ---- */

/* a C-contiguous float64 view of obj (1 or 2 dimensions), or 0 with no error set: the caller's
   Python path then converts the input, or refuses it with the right error */
static int doubles(Py_buffer *view, PyObject *obj) {
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyErr_Clear();
        return 0;
    }
    if (view->itemsize == 8 && view->format && strcmp(view->format, "d") == 0 && (view->ndim == 1 || view->ndim == 2))
        return 1;
    PyBuffer_Release(view);
    return 0;
}

/* self = (address of the solver's block, the Descent class, a callable returning a copy of the
   block's z, the block). The starts are read where they are (a pose, or rows of poses with their
   tensions after them); the result and the QR cache are the block's, as in cdpr_solve. Returns the
   Descent, or None when lengths or starts are not float64 arrays of the right shapes. */
static PyObject *python_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "solve(lengths, starts, ftol, cap) takes 4 arguments");
        return NULL;
    }
    double *block = PyLong_AsVoidPtr(PyTuple_GET_ITEM(self, 0));
    double ftol = PyFloat_AsDouble(args[2]), cap = PyFloat_AsDouble(args[3]);
    if (PyErr_Occurred()) return NULL;
    Py_buffer lengths, starts;
    if (!doubles(&lengths, args[0])) Py_RETURN_NONE;
    if (!doubles(&starts, args[1])) {
        PyBuffer_Release(&lengths);
        Py_RETURN_NONE;
    }
    long long count = starts.ndim == 1 ? 1 : (long long)starts.shape[0], stride = starts.shape[starts.ndim - 1];
    int fits = lengths.ndim == 1 && lengths.shape[0] == NC && count > 0 && stride >= 6;
    double *out = block + 3 + NC, *cache = out + NZ + RESULT_FIELDS;
    if (fits) {
        Py_BEGIN_ALLOW_THREADS
        solve(out, lengths.buf, starts.buf, count, stride, ftol, (long long)cap, cache);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&lengths);
    PyBuffer_Release(&starts);
    if (!fits) Py_RETURN_NONE;
    const double *counts = out + NZ; /* delta, iterations, calls, root, starts tried, QR steps */
    PyObject *fields[7] = {
        PyObject_CallNoArgs(PyTuple_GET_ITEM(self, 2)), PyFloat_FromDouble(counts[0]),
        PyLong_FromLongLong((long long)counts[1]), PyLong_FromLongLong((long long)counts[2]),
        PyBool_FromLong(counts[3] > 0), PyLong_FromLongLong((long long)counts[4]),
        PyLong_FromLongLong((long long)counts[5]),
    };
    PyObject *found = NULL;
    int complete = 1;
    for (int i = 0; i < 7; ++i) complete = complete && fields[i] != NULL;
    if (complete) found = PyObject_Vectorcall(PyTuple_GET_ITEM(self, 1), fields, 7, NULL);
    for (int i = 0; i < 7; ++i) Py_XDECREF(fields[i]);
    return found;
}

static PyMethodDef python_solve_definition = {
    "solve", (PyCFunction)(void (*)(void))python_solve, METH_FASTCALL,
    "solve(lengths, starts, ftol, cap) -> Descent, or None for inputs the Python path must convert",
};

/* the builtin function solve bound to state (a tuple, see python_solve); a new reference */
PyObject *cdpr_python_solve(PyObject *state) {
    if (!PyTuple_Check(state) || PyTuple_GET_SIZE(state) != 4 || !PyLong_Check(PyTuple_GET_ITEM(state, 0))) {
        PyErr_SetString(PyExc_TypeError, "state must be (address, Descent, copy of z, block)");
        return NULL;
    }
    return PyCFunction_New(&python_solve_definition, state);
}
#endif
