/* Real modal LTI filter for identification/_filter.py (compiled at first use).
 *
 * For each of k records: xi(t+1) = Lambda xi(t) + f(t), xi(0) = xi0, and
 * out(t) = C xi(t), where Lambda is block diagonal: a 1x1 block (real pole
 * lam) or a 2x2 block acting on (Re z, Im z) as multiplication of
 * z = Re z + i Im z by lam = re + i im.
 * Layouts (C order): forcing (k, N, n), xi0 (k, n) or NULL, ct (p, n),
 * out (k, N, p).
 */
#include <stdlib.h>

int eb_modal_filter(int n, long N, int k, int nblocks, const int *brow, const int *bpair,
                    const double *bre, const double *bim, const double *forcing,
                    const double *xi0, int p, const double *ct, double *out)
{
    double *xi = (double *)malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    if (xi == NULL) return -1;
    for (int r = 0; r < k; ++r) {
        for (int i = 0; i < n; ++i) xi[i] = xi0 ? xi0[(long)r * n + i] : 0.0;
        const double *f = forcing + (long)r * N * n;
        double *o = out + (long)r * N * p;
        for (long t = 0; t < N; ++t) {
            for (int q = 0; q < p; ++q) {
                const double *c = ct + (long)q * n;
                double s = 0.0;
                for (int i = 0; i < n; ++i) s += c[i] * xi[i];
                o[t * p + q] = s;
            }
            const double *ft = f + t * n;
            for (int b = 0; b < nblocks; ++b) {
                int row = brow[b];
                if (!bpair[b]) {
                    xi[row] = bre[b] * xi[row] + ft[row];
                } else {
                    double re = xi[row], im = xi[row + 1];
                    xi[row] = bre[b] * re - bim[b] * im + ft[row];
                    xi[row + 1] = bim[b] * re + bre[b] * im + ft[row + 1];
                }
            }
        }
    }
    free(xi);
    return 0;
}
