/* Real modal LTI filter for identification/_filter.py (compiled at first use).
 *
 * For each of k records r: xi(t+1) = Lambda xi(t) + f_r(t), xi(0) = xi0[r],
 * out_r(t) = C xi(t), with the forcing formed on the fly from the record's
 * input terms, f_r(t) = sum_i TB_ri v_ri(t) (TB_ri given transposed, (m_ri, n) row-major,
 * v_ri: element (t, j) at v + t * rstride + j * cstride), so no (k, N, n)
 * forcing array and no BLAS call is needed.  A term whose TB_ri is NULL holds
 * the forcing itself (m_ri = n: v_ri(t) is added as it is), for a caller that
 * formed a wide term's forcing by one BLAS product.
 * Lambda is block diagonal: a 1x1 block (real pole re) or a 2x2 block on
 * (Re z, Im z) multiplying z by re + i im.
 * Layouts (C order): xi0 (k, n) or NULL, ct (p, n), out (k, N, p).
 * Returns 0, or -1 when the work buffer cannot be allocated.
 */
#include <stdlib.h>

#define EB_CHUNK 256

/* Time is processed in chunks of EB_CHUNK samples: the forcing of the chunk
 * is formed first for every record (no recursion, vectorisable), then the
 * recursions advance sample by sample, every block of every record in one
 * step (they are independent chains, so their multiply-adds overlap instead
 * of each waiting on its own latency), then the outputs of the chunk are
 * formed. */
int eb_modal_run(int n, long N, int k, int nblocks, const int *brow, const int *bpair,
                 const double *bre, const double *bim, const int *nterms, const int *mterm,
                 const long *rstride, const long *cstride, const double *const *vptr,
                 const double *const *tbptr, const double *xi0, int p, const double *ct,
                 double *out)
{
    const long cn = (long)EB_CHUNK * n;
    double *buf = (double *)malloc(sizeof(double) * (size_t)(2 * cn * k + (long)n * k + 3 * nblocks + 1));
    int *ibuf = (int *)malloc(sizeof(int) * (size_t)(k + 1 + 2 * nblocks));
    if (buf == NULL || ibuf == NULL) { free(buf); free(ibuf); return -1; }
    double *restrict fb = buf;               /* (k, CHUNK, n) */
    double *restrict xs = buf + cn * k;      /* (k, CHUNK, n) */
    double *restrict xi = buf + 2 * cn * k;  /* (k, n) */
    double *rre = xi + (long)n * k, *cre = rre + nblocks, *cim = cre + nblocks;
    int *first = ibuf, *rrow = ibuf + k + 1, *crow = rrow + nblocks;
    /* Real and complex blocks apart, so the per-sample loops carry no branch. */
    int nr = 0, nc = 0;
    for (int b = 0; b < nblocks; ++b) {
        if (bpair[b]) { crow[nc] = brow[b]; cre[nc] = bre[b]; cim[nc] = bim[b]; ++nc; }
        else { rrow[nr] = brow[b]; rre[nr] = bre[b]; ++nr; }
    }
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
                if (tb == NULL) {
                    for (int tt = 0; tt < len; ++tt) {
                        const double *restrict v = v0 + tt * rs;
                        double *restrict ft = fr + (long)tt * n;
                        for (int i = 0; i < n; ++i) ft[i] += v[i * cs];
                    }
                    continue;
                }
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
        for (int tt = 0; tt < len; ++tt) {
            for (int r = 0; r < k; ++r) {
                double *restrict x = xi + (long)r * n;
                const double *restrict f = fb + cn * r + (long)tt * n;
                double *restrict xo = xs + cn * r + (long)tt * n;
                for (int i = 0; i < n; ++i) xo[i] = x[i];
                for (int q = 0; q < nr; ++q) {
                    const int row = rrow[q];
                    x[row] = rre[q] * x[row] + f[row];
                }
                for (int q = 0; q < nc; ++q) {
                    const int row = crow[q];
                    const double re = x[row], im = x[row + 1];
                    x[row] = cre[q] * re - cim[q] * im + f[row];
                    x[row + 1] = cim[q] * re + cre[q] * im + f[row + 1];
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
    free(ibuf);
    free(buf);
    return 0;
}
