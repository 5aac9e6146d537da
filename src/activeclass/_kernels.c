/* activeclass._kernels: the one-step information gain of a dense TabularModel in C.
 *
 * The same quantity, operations and order as TabularModel.information_gain followed by the
 * clipping of activeclass.objectives.information_gain (see src/activeclass/observation.py):
 * with the precomputed block of shape (M * O + 1, N) -- rows [0, K), K = M * (O - 1), the
 * likelihood rows of every outcome but one per view (view-major); rows [K, K + M) the
 * entropies H(O_m | h); the last row all ones -- and a belief b,
 *
 *     r = block @ b,   p_left(m) = r[-1] - sum_t r[m * (O - 1) + t],
 *     IG(m) = sum_t -r log r + (-p_left log p_left) - r[K + m],
 *
 * with -x log x = 0 for x <= 0 (0 log 0 = 0, and a negative rounding residue of p_left counts
 * as 0), then clipped to [0, H(b)]. Only the dot products (summation order) and the libm log
 * and exp differ from numpy, so results agree to a few ulps, not bit for bit.
 *
 * The kernel takes the block transposed, (N, M * O + 1), C-contiguous (see dots below).
 * Arrays arrive through the buffer protocol (no numpy headers at build time): C-contiguous
 * float64. The Python wrapper (activeclass.objectives.information_gain) allocates the output.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <math.h>
#include <string.h>

/* belief modes: the wrapper's three kinds of input */
#define MODE_PROBS 0     /* validated, normalized probabilities (trusted) */
#define MODE_LOG 1       /* a Belief's normalized log-probabilities (trusted); -inf = ruled out */
#define MODE_RAW 2       /* a user's probability array: checked and renormalized here */

/* stack scratch up to this many doubles; more is taken from the heap */
#define STACK_DOUBLES 512
/* release the GIL when one call multiplies more than this many block entries */
#define NOGIL_WORK 200000

static int
is_float64(const Py_buffer *view)
{
    const char *f = view->format;
    if (view->itemsize != 8 || f == NULL) {
        return 0;
    }
    if (f[0] == '@' || f[0] == '=') {
        f++;
    }
#if PY_LITTLE_ENDIAN
    else if (f[0] == '<') {
        f++;
    }
#else
    else if (f[0] == '>' || f[0] == '!') {
        f++;
    }
#endif
    return f[0] == 'd' && f[1] == '\0';
}

/* -x log x, 0 for x <= 0 (numpy path: log where x > 0, else 0; times x; negated) */
static inline double
neg_xlogx(double x)
{
    return x > 0.0 ? -(log(x) * x) : 0.0;
}

/* r = block @ p with the block stored transposed, blockt[h, j] = block[j, h]: one
 * multiply-add of row h into all of r per hypothesis. Every r[j] is a plain left-to-right sum
 * over h, and the inner loop runs over independent j, so the compiler vectorizes it without
 * reassociating any sum (no -ffast-math) and no horizontal reduction is left (at N = 5 this
 * was 7x faster than row-by-row dot products, at N = 1,000 about 15% slower). target_clones
 * builds it for AVX-512 and AVX2 + FMA beside the baseline and picks one at load time (GCC on
 * x86-64 with glibc, which provides the ifunc dispatch; elsewhere the portable loop).
 * Hypotheses with zero belief are skipped: adding 0 * L changes no sum. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__GLIBC__)
#define DOT_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DOT_CLONES
#endif

DOT_CLONES static void
dots(const double *restrict blockt, Py_ssize_t rows, Py_ssize_t n, const double *restrict p,
     double *restrict r)
{
    Py_ssize_t h, j;
    for (j = 0; j < rows; j++) {
        r[j] = 0.0;
    }
    for (h = 0; h < n; h++) {
        const double ph = p[h];
        const double *restrict row = blockt + h * rows;
        if (ph == 0.0) {
            continue;
        }
        for (j = 0; j < rows; j++) {
            r[j] += row[j] * ph;
        }
    }
}

/* The probabilities of one belief row into p (may alias x for MODE_PROBS) and H(b).
 * Returns 0 when a MODE_RAW row is not a probability vector within tol. */
static int
belief_row(const double *x, const double *given, Py_ssize_t n, int mode, double tol, double *p,
           const double **pp, double *h_out)
{
    double h = 0.0;
    Py_ssize_t i;
    if (mode == MODE_LOG && given != NULL) { /* exp(x) computed by the caller */
        for (i = 0; i < n; i++) {
            if (given[i] > 0.0) {
                h -= given[i] * x[i];
            }
        }
        *pp = given;
    }
    else if (mode == MODE_PROBS) {
        for (i = 0; i < n; i++) {
            h += neg_xlogx(x[i]);
        }
        *pp = x;
    }
    else if (mode == MODE_LOG) {
        for (i = 0; i < n; i++) {
            double v = exp(x[i]);
            p[i] = v;
            /* -p log p with log p = x: saves N logs (x = -inf gives p = 0, no term) */
            if (v > 0.0) {
                h -= v * x[i];
            }
        }
        *pp = p;
    }
    else {
        double s = 0.0;
        for (i = 0; i < n; i++) {
            double v = x[i];
            if (!(v >= 0.0 && v <= DBL_MAX)) { /* negative, NaN or infinite */
                return 0;
            }
            s += v;
        }
        if (!(fabs(s - 1.0) <= tol)) {
            return 0;
        }
        for (i = 0; i < n; i++) {
            double v = x[i] / s;
            p[i] = v;
            h += neg_xlogx(v);
        }
        *pp = p;
    }
    *h_out = h;
    return 1;
}

/* IG of every view for one belief (p, H(b)) into out[0:m]; r is scratch of m * o + 1. */
static void
gain_row(const double *blockt, Py_ssize_t n, Py_ssize_t m, Py_ssize_t o, const double *p,
         double hb, double *r, double *out)
{
    const Py_ssize_t rows = m * o + 1, k = m * (o - 1);
    Py_ssize_t v, t;
    dots(blockt, rows, n, p, r);
    const double total = r[rows - 1];
    for (v = 0; v < m; v++) {
        double h;
        if (o == 1) { /* one outcome: H(O_m | b) = -1 log 1 = 0 */
            h = neg_xlogx(total) - r[k + v];
        }
        else {
            const double *kept = r + v * (o - 1);
            double p_left = total - kept[0];
            h = neg_xlogx(kept[0]);
            for (t = 1; t < o - 1; t++) {
                p_left -= kept[t];
                h += neg_xlogx(kept[t]);
            }
            h += neg_xlogx(p_left);
            h -= r[k + v];
        }
        /* clip to [0, H(b)]: max first, then min, as numpy.maximum / numpy.minimum */
        h = h > 0.0 ? h : 0.0;
        out[v] = h < hb ? h : hb;
    }
}

static int
get_buffer(PyObject *obj, Py_buffer *view, int flags)
{
    if (PyObject_GetBuffer(obj, view, flags | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        return 0;
    }
    if (!is_float64(view)) {
        PyBuffer_Release(view);
        return 0;
    }
    return 1;
}

PyDoc_STRVAR(information_gain_doc,
"information_gain(blockt, x, out, n_outcomes, mode, tol, probs=None, /) -> bool\n\n"
"Clipped one-step information gain of every view into ``out`` ((M,) or (B, M)) for the\n"
"belief(s) ``x`` ((N,) or (B, N)) under a TabularModel's block, transposed ((N, M * O + 1)).\n"
"``mode``: 0 validated probabilities, 1 normalized log-probabilities, 2 probabilities to\n"
"check (finite, >= 0, summing to 1 within ``tol``) and renormalize. In mode 1, ``probs``\n"
"(same shape as ``x``) may give ``exp(x)`` already computed. Returns False, writing\n"
"nothing meaningful, when ``x`` is not a C-contiguous float64 array of matching shape or a\n"
"mode-2 row fails its check: the caller then takes the numpy path, which raises the\n"
"documented error. Raises ValueError or TypeError for a malformed block or out.");

static PyObject *
information_gain(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer bv, xv, ov, gv;
    int have_given = 0;
    double stack[STACK_DOUBLES];
    double *scratch = stack;
    PyObject *result = NULL;
    int ok = 1;

    if (nargs != 6 && nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "information_gain takes 6 or 7 positional arguments");
        return NULL;
    }
    const long o_arg = PyLong_AsLong(args[3]);
    const long mode = PyLong_AsLong(args[4]);
    const double tol = PyFloat_AsDouble(args[5]);
    if (PyErr_Occurred()) {
        return NULL;
    }
    if (o_arg < 1 || mode < MODE_PROBS || mode > MODE_RAW) {
        PyErr_SetString(PyExc_ValueError, "n_outcomes must be >= 1 and mode 0, 1 or 2");
        return NULL;
    }
    if (!get_buffer(args[0], &bv, PyBUF_ND)) {
        if (!PyErr_Occurred()) {
            PyErr_SetString(PyExc_TypeError, "blockt: expected a C-contiguous float64 array");
        }
        return NULL;
    }
    if (!get_buffer(args[2], &ov, PyBUF_ND | PyBUF_WRITABLE)) {
        if (!PyErr_Occurred()) {
            PyErr_SetString(PyExc_TypeError, "out: expected a writable C-contiguous float64 array");
        }
        PyBuffer_Release(&bv);
        return NULL;
    }
    if (!get_buffer(args[1], &xv, PyBUF_ND)) {
        /* not an array this path takes (strided, another dtype): the numpy path decides */
        PyErr_Clear();
        PyBuffer_Release(&ov);
        PyBuffer_Release(&bv);
        Py_RETURN_FALSE;
    }

    if (nargs == 7 && args[6] != Py_None) {
        if (mode != MODE_LOG || !get_buffer(args[6], &gv, PyBUF_ND)) {
            if (!PyErr_Occurred()) {
                PyErr_SetString(PyExc_TypeError,
                                "probs: only in mode 1, a C-contiguous float64 array");
            }
            PyBuffer_Release(&xv);
            PyBuffer_Release(&ov);
            PyBuffer_Release(&bv);
            return NULL;
        }
        have_given = 1;
    }

    const Py_ssize_t o = (Py_ssize_t)o_arg;
    const Py_ssize_t m = ov.ndim >= 1 ? ov.shape[ov.ndim - 1] : 0;
    const Py_ssize_t n = bv.ndim == 2 ? bv.shape[0] : 0;
    if (bv.ndim != 2 || m < 1 || n < 1 || bv.shape[1] != m * o + 1 || ov.ndim < 1 ||
        ov.ndim > 2) {
        PyErr_SetString(PyExc_ValueError,
                        "blockt must have shape (N, M * n_outcomes + 1) and out (M,) or (B, M)");
        goto done;
    }
    if (have_given && (gv.ndim != xv.ndim || gv.len != xv.len)) {
        PyErr_SetString(PyExc_ValueError, "probs: must have the shape of x");
        goto done;
    }
    if (xv.ndim != ov.ndim || xv.shape[xv.ndim - 1] != n ||
        (xv.ndim == 2 && xv.shape[0] != ov.shape[0])) {
        /* wrong shape for this problem: the numpy path names the error */
        result = Py_False;
        Py_INCREF(result);
        goto done;
    }
    const Py_ssize_t n_batch = xv.ndim == 2 ? xv.shape[0] : 1;
    const Py_ssize_t need = (m * o + 1) + n;
    if (need > STACK_DOUBLES) {
        scratch = PyMem_Malloc((size_t)need * sizeof(double));
        if (scratch == NULL) {
            PyErr_NoMemory();
            goto done;
        }
    }
    {
        const double *blockt = (const double *)bv.buf;
        const double *x = (const double *)xv.buf;
        const double *given = have_given ? (const double *)gv.buf : NULL;
        double *out = (double *)ov.buf;
        double *r = scratch, *p = scratch + (m * o + 1);
        const int nogil = (double)n_batch * (double)(m * o + 1) * (double)n > NOGIL_WORK;
        PyThreadState *ts = NULL;
        Py_ssize_t b;
        if (nogil) {
            ts = PyEval_SaveThread();
        }
        for (b = 0; b < n_batch && ok; b++) {
            const double *pb;
            double hb;
            if (!belief_row(x + b * n, given ? given + b * n : NULL, n, (int)mode, tol, p, &pb,
                            &hb)) {
                ok = 0;
                break;
            }
            gain_row(blockt, n, m, o, pb, hb, r, out + b * m);
        }
        if (nogil) {
            PyEval_RestoreThread(ts);
        }
    }
    result = ok ? Py_True : Py_False;
    Py_INCREF(result);
done:
    if (scratch != stack) {
        PyMem_Free(scratch);
    }
    if (have_given) {
        PyBuffer_Release(&gv);
    }
    PyBuffer_Release(&xv);
    PyBuffer_Release(&ov);
    PyBuffer_Release(&bv);
    return result;
}

static PyMethodDef kernel_methods[] = {
    {"information_gain", (PyCFunction)(void (*)(void))information_gain, METH_FASTCALL,
     information_gain_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "activeclass._kernels",
    .m_doc = "Compiled kernels of activeclass (optional; the numpy code is the reference and "
             "fallback).",
    .m_size = 0,
    .m_methods = kernel_methods,
};

PyMODINIT_FUNC
PyInit__kernels(void)
{
    return PyModule_Create(&kernel_module);
}
