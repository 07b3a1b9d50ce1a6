/* Real modal LTI filter for identification/_filter.py (compiled at first use).
 *
 * For each of k records r: xi(t+1) = Lambda xi(t) + f_r(t), xi(0) = xi0[r],
 * out_r(t) = C xi(t), with the forcing formed on the fly from the record's
 * input terms, f_r(t) = sum_i TB_ri v_ri(t) (TB_ri given transposed, (m_ri, n) row-major,
 * v_ri: element (t, j) at v + t * rstride + j * cstride), so no (k, N, n)
 * forcing array and no BLAS call is needed.
 * Lambda is block diagonal: a 1x1 block (real pole re) or a 2x2 block on
 * (Re z, Im z) multiplying z by re + i im.
 * Layouts (C order): xi0 (k, n) or NULL, ct (p, n), out (k, N, p).
 */
#include <stdlib.h>

#define EB_CHUNK 256

/* Time is processed in chunks of EB_CHUNK samples: the forcing of the chunk
 * is formed first for every record (no recursion, vectorisable), then each
 * modal block runs its recursion over the chunk for all records at once (the
 * records' recursions are independent chains, so interleaving them hides the
 * multiply-add latency that bounds a single first-order recursion), then the
 * outputs of the chunk are formed. */
int eb_modal_run(int n, long N, int k, int nblocks, const int *brow, const int *bpair,
                 const double *bre, const double *bim, const int *nterms, const int *mterm,
                 const long *rstride, const long *cstride, const double *const *vptr,
                 const double *const *tbptr, const double *xi0, int p, const double *ct,
                 double *out)
{
    const long cn = (long)EB_CHUNK * n;
    double *buf = (double *)malloc(sizeof(double) * (size_t)(2 * cn * k + 2 * (long)n * k + 1));
    if (buf == NULL) return -1;
    double *restrict fb = buf;               /* (k, CHUNK, n) */
    double *restrict xs = buf + cn * k;      /* (k, CHUNK, n) */
    double *restrict xi = buf + 2 * cn * k;  /* (k, n) */
    double *restrict xj = xi + (long)n * k;  /* (2k) scratch per block */
    int *first = (int *)malloc(sizeof(int) * (size_t)(k + 1));
    if (first == NULL) { free(buf); return -1; }
    first[0] = 0;
    for (int r = 0; r < k; ++r) first[r + 1] = first[r] + nterms[r];
    for (long q = 0; q < (long)n * k; ++q) xi[q] = xi0 ? xi0[q] : 0.0;
    for (long t0 = 0; t0 < N; t0 += EB_CHUNK) {
        const int len = (int)(N - t0 < EB_CHUNK ? N - t0 : EB_CHUNK);
        for (int r = 0; r < k; ++r) {
            double *restrict fr = fb + cn * r;
            for (long q = 0; q < (long)len * n; ++q) fr[q] = 0.0;
            for (int h = first[r]; h < first[r + 1]; ++h) {
                const int mj = mterm[h];
                const long cs = cstride[h], rs = rstride[h];
                const double *restrict tb = tbptr[h];
                const double *restrict v0 = vptr[h] + t0 * rs;
                for (int tt = 0; tt < len; ++tt) {
                    const double *restrict v = v0 + tt * rs;
                    double *restrict ft = fr + (long)tt * n;
                    for (int j = 0; j < mj; ++j) {
                        const double vj = v[j * cs];
                        const double *restrict tj = tb + (long)j * n;
                        for (int i = 0; i < n; ++i) ft[i] += tj[i] * vj;
                    }
                }
            }
        }
        for (int b = 0; b < nblocks; ++b) {
            const int row = brow[b];
            const double lr = bre[b];
            if (!bpair[b]) {
                for (int r = 0; r < k; ++r) xj[r] = xi[(long)r * n + row];
                for (int tt = 0; tt < len; ++tt) {
                    const long o = (long)tt * n + row;
                    for (int r = 0; r < k; ++r) {
                        const double x = xj[r];
                        xs[cn * r + o] = x;
                        xj[r] = lr * x + fb[cn * r + o];
                    }
                }
                for (int r = 0; r < k; ++r) xi[(long)r * n + row] = xj[r];
            } else {
                const double li = bim[b];
                for (int r = 0; r < k; ++r) {
                    xj[2 * r] = xi[(long)r * n + row];
                    xj[2 * r + 1] = xi[(long)r * n + row + 1];
                }
                for (int tt = 0; tt < len; ++tt) {
                    const long o = (long)tt * n + row;
                    for (int r = 0; r < k; ++r) {
                        const double re = xj[2 * r], im = xj[2 * r + 1];
                        xs[cn * r + o] = re;
                        xs[cn * r + o + 1] = im;
                        xj[2 * r] = lr * re - li * im + fb[cn * r + o];
                        xj[2 * r + 1] = li * re + lr * im + fb[cn * r + o + 1];
                    }
                }
                for (int r = 0; r < k; ++r) {
                    xi[(long)r * n + row] = xj[2 * r];
                    xi[(long)r * n + row + 1] = xj[2 * r + 1];
                }
            }
        }
        for (int r = 0; r < k; ++r) {
            double *restrict ot = out + ((long)r * N + t0) * p;
            const double *restrict xr = xs + cn * r;
            for (int tt = 0; tt < len; ++tt) {
                const double *restrict x = xr + (long)tt * n;
                for (int q = 0; q < p; ++q) {
                    const double *restrict c = ct + (long)q * n;
                    double s = 0.0;
                    for (int i = 0; i < n; ++i) s += c[i] * x[i];
                    ot[(long)tt * p + q] = s;
                }
            }
        }
    }
    free(first);
    free(buf);
    return 0;
}
