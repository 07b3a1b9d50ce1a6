/* Per-sample score-statistic monitor for monitoring/_streaming.py (compiled at first use).
 *
 * One call processes nsamp samples.  Integer parameters ip:
 *   [0] n  [1] p  [2] m  [3] nc  [4] d  [5] ring (max delay + 1)  [6] burn_in
 *   [7] window (0: none), then term_off (m+1), term_ch (nf), term_pw (nf),
 *   delays (m), fkind (d: 0 output bias, 1 input gain, 2 input bias), fidx (d),
 *   sched (m: 1 where the term is read behind the delay schedule's v(t)).
 * With a scheduled term each input row carries nc + 1 values, the last being v(t) (samples,
 * the schedule evaluated by the caller); term j is then read at s - v(s), s = t - delay_j,
 * between the two neighbouring samples (identification._schedule.fractional_delay).
 * Double parameters dp: F (n*n), Bw (n*m), K (n*p), H (p*n), A (p*m),
 *   Linv (p*p), yoff (p), toff (m), tscale (m), all row-major.
 * State st: [0] t, x (n), dx (d*n), zring (ring*m), dzring (ring*d*m),
 *   U (d), I (d*d), cring ((window+1)*(d+d*d)), vring (ring).
 * Output per sample (nout = 2 + p + d + d*d): W, W_window, nu, s, I_t.
 * Returns 0, or r + 1 when sample r holds NaN/inf (samples before it are
 * processed, the state is left as it was before sample r).
 * The recursions are those of the batch computation (monitoring/_score.py):
 *   nu = y - yoff - H x - A w,  x+ = F x + Bw w + K (y - yoff),
 *   dnu_a = dy_a - H dx_a - A dw_a,  dx_a+ = F dx_a + Bw dw_a + K dy_a.
 */
#include <math.h>
#include <string.h>

static double quad(int d, const double *U, const double *I)
{
    if (d == 1) return I[0] > 0 ? U[0] * U[0] / I[0] : NAN;
    for (int a = 0; a < d; ++a)
        if (!(I[a * d + a] > 0)) return NAN;
    if (d == 2) {
        double a = I[0], b = I[1], c = I[3];
        double det = a * c - b * b;
        if (!(det > 1e-10 * a * c)) return NAN;
        return (c * U[0] * U[0] - 2 * b * U[0] * U[1] + a * U[1] * U[1]) / det;
    }
    double C[d * d], z[d], sd[d];
    for (int a = 0; a < d; ++a) sd[a] = sqrt(I[a * d + a]);
    for (int a = 0; a < d; ++a) {
        z[a] = U[a] / sd[a];
        for (int b = 0; b < d; ++b) C[a * d + b] = I[a * d + b] / (sd[a] * sd[b]);
    }
    for (int j = 0; j < d; ++j) { /* Cholesky of the correlation form */
        double s = C[j * d + j];
        for (int k = 0; k < j; ++k) s -= C[j * d + k] * C[j * d + k];
        if (!(s > 1e-10)) return NAN;
        double l = sqrt(s);
        C[j * d + j] = l;
        for (int i = j + 1; i < d; ++i) {
            double r = C[i * d + j];
            for (int k = 0; k < j; ++k) r -= C[i * d + k] * C[j * d + k];
            C[i * d + j] = r / l;
        }
    }
    double q = 0.0;
    for (int i = 0; i < d; ++i) { /* forward solve L v = z, q = |v|^2 */
        double r = z[i];
        for (int k = 0; k < i; ++k) r -= C[i * d + k] * z[k];
        z[i] = r / C[i * d + i];
        q += z[i] * z[i];
    }
    return q;
}

/* out = Linv in, Linv lower triangular (p x p, row-major): whitening by R = L L'. */
static void whiten(int p, const double *Linv, const double *in, double *out)
{
    for (int k = 0; k < p; ++k) {
        double v = 0.0;
        for (int l = 0; l <= k; ++l) v += Linv[k * p + l] * in[l];
        out[k] = v;
    }
}

static double ipow(double x, int p)
{
    double v = 1.0;
    for (int k = 0; k < p; ++k) v *= x;
    return v;
}

int eb_stream_run(const int *ip, const double *dp, double *st, long nsamp,
                  const double *Y, const double *Uin, double *out)
{
    const int n = ip[0], p = ip[1], m = ip[2], nc = ip[3], d = ip[4], ring = ip[5];
    const int burn_in = ip[6], window = ip[7];
    const int *term_off = ip + 8;
    const int nf = term_off[m];
    const int *term_ch = term_off + m + 1, *term_pw = term_ch + nf;
    const int *delays = term_pw + nf, *fkind = delays + m, *fidx = fkind + d, *sched = fidx + d;
    const double *F = dp, *Bw = F + n * n, *K = Bw + n * m, *H = K + n * p, *A = H + p * n;
    const double *Linv = A + p * m, *yoff = Linv + p * p, *toff = yoff + p, *tsc = toff + m;
    double *x = st + 1, *dx = x + n, *zr = dx + d * n, *dzr = zr + ring * m;
    double *U = dzr + ring * d * m, *I = U + d, *cr = I + d * d;
    const int nout = 2 + p + d + d * d, csz = d + d * d;
    double *vr = cr + (window + 1) * csz;
    int has_v = 0;
    for (int j = 0; j < m; ++j) has_v |= sched[j];
    const int nin = nc + has_v;
    double w[m > 0 ? m : 1], dw[d * m > 0 ? d * m : 1], yc[p], dy[d * p > 0 ? d * p : 1];
    double nu[p], e[p], dnu[p], de[d * p > 0 ? d * p : 1], xn[n > 0 ? n : 1];
    for (long r = 0; r < nsamp; ++r) {
        const double *u = Uin + r * nin, *y = Y + r * p;
        double *o = out + r * nout;
        for (int c = 0; c < nin; ++c)
            if (!isfinite(u[c])) return (int)(r + 1);
        for (int k = 0; k < p; ++k)
            if (!isfinite(y[k])) return (int)(r + 1);
        long t = (long)st[0];
        int slot = (int)(t % ring);
        double *zs = zr + slot * m, *dzs = dzr + (long)slot * d * m;
        if (has_v) vr[slot] = u[nc];
        for (int j = 0; j < m; ++j) {
            double v = 1.0;
            for (int f = term_off[j]; f < term_off[j + 1]; ++f) v *= ipow(u[term_ch[f]], term_pw[f]);
            zs[j] = (v - toff[j]) / tsc[j];
            for (int a = 0; a < d; ++a) {
                double g = 0.0;
                if (fkind[a] != 0) {
                    int c = fidx[a];
                    for (int f = term_off[j]; f < term_off[j + 1]; ++f) {
                        if (term_ch[f] != c) continue;
                        double pr = term_pw[f] * ipow(u[c], term_pw[f] - 1);
                        for (int f2 = term_off[j]; f2 < term_off[j + 1]; ++f2)
                            if (f2 != f) pr *= ipow(u[term_ch[f2]], term_pw[f2]);
                        g = pr * (fkind[a] == 1 ? u[c] : -1.0);
                    }
                }
                dzs[a * m + j] = g / tsc[j];
            }
        }
        for (int j = 0; j < m; ++j) {
            long tj = t - delays[j];
            if (sched[j] && tj >= 0) {
                /* (1 - f) z(s - i) + f z(s - i - 1), i = floor(v(s)), s = tj; zero before 0 */
                double vs = vr[tj % ring], fl = floor(vs), f = vs - fl;
                long p0 = tj - (long)fl, p1 = p0 - 1;
                double w0 = p0 >= 0 ? 1.0 - f : 0.0, w1 = p1 >= 0 ? f : 0.0;
                int s0 = p0 >= 0 ? (int)(p0 % ring) : 0, s1 = p1 >= 0 ? (int)(p1 % ring) : 0;
                w[j] = w0 * zr[s0 * m + j] + w1 * zr[s1 * m + j];
                for (int a = 0; a < d; ++a)
                    dw[a * m + j] = w0 * dzr[(long)s0 * d * m + a * m + j]
                                    + w1 * dzr[(long)s1 * d * m + a * m + j];
            } else if (tj < 0) {
                w[j] = 0.0;
                for (int a = 0; a < d; ++a) dw[a * m + j] = 0.0;
            } else {
                int sl = (int)(tj % ring);
                w[j] = zr[sl * m + j];
                for (int a = 0; a < d; ++a) dw[a * m + j] = dzr[(long)sl * d * m + a * m + j];
            }
        }
        for (int k = 0; k < p; ++k) yc[k] = y[k] - yoff[k];
        for (int a = 0; a < d; ++a)
            for (int k = 0; k < p; ++k) dy[a * p + k] = (fkind[a] == 0 && fidx[a] == k) ? -1.0 : 0.0;
        for (int k = 0; k < p; ++k) {
            double v = yc[k];
            for (int i = 0; i < n; ++i) v -= H[k * n + i] * x[i];
            for (int j = 0; j < m; ++j) v -= A[k * m + j] * w[j];
            nu[k] = v;
        }
        whiten(p, Linv, nu, e);
        for (int a = 0; a < d; ++a) {
            const double *dxa = dx + a * n, *dwa = dw + a * m;
            for (int k = 0; k < p; ++k) {
                double v = dy[a * p + k];
                for (int i = 0; i < n; ++i) v -= H[k * n + i] * dxa[i];
                for (int j = 0; j < m; ++j) v -= A[k * m + j] * dwa[j];
                dnu[k] = v;
            }
            whiten(p, Linv, dnu, de + a * p);
        }
        int used = t >= burn_in;
        double *s = o + 2 + p, *It = s + d;
        for (int k = 0; k < p; ++k) o[2 + k] = nu[k];
        for (int a = 0; a < d; ++a) {
            double v = 0.0;
            for (int k = 0; k < p; ++k) v -= de[a * p + k] * e[k];
            s[a] = used ? v : 0.0;
            for (int b = 0; b < d; ++b) {
                double q = 0.0;
                for (int k = 0; k < p; ++k) q += de[a * p + k] * de[b * p + k];
                It[a * d + b] = used ? q : 0.0;
            }
        }
        for (int a = 0; a < d; ++a) U[a] += s[a];
        for (int a = 0; a < d * d; ++a) I[a] += It[a];
        o[0] = quad(d, U, I);
        if (window > 0) {
            double Uw[d], Iw[d * d];
            long tl = t - window;
            if (tl < 0) {
                memcpy(Uw, U, sizeof(double) * d);
                memcpy(Iw, I, sizeof(double) * d * d);
            } else {
                const double *c = cr + (tl % (window + 1)) * csz;
                for (int a = 0; a < d; ++a) Uw[a] = U[a] - c[a];
                for (int a = 0; a < d * d; ++a) Iw[a] = I[a] - c[d + a];
            }
            o[1] = quad(d, Uw, Iw);
            double *c = cr + (t % (window + 1)) * csz;
            memcpy(c, U, sizeof(double) * d);
            memcpy(c + d, I, sizeof(double) * d * d);
        } else {
            o[1] = NAN;
        }
        /* state updates */
        for (int i = 0; i < n; ++i) {
            double v = 0.0;
            for (int l = 0; l < n; ++l) v += F[i * n + l] * x[l];
            for (int j = 0; j < m; ++j) v += Bw[i * m + j] * w[j];
            for (int k = 0; k < p; ++k) v += K[i * p + k] * yc[k];
            xn[i] = v;
        }
        memcpy(x, xn, sizeof(double) * n);
        for (int a = 0; a < d; ++a) {
            double *dxa = dx + a * n;
            const double *dwa = dw + a * m;
            for (int i = 0; i < n; ++i) {
                double v = 0.0;
                for (int l = 0; l < n; ++l) v += F[i * n + l] * dxa[l];
                for (int j = 0; j < m; ++j) v += Bw[i * m + j] * dwa[j];
                for (int k = 0; k < p; ++k) v += K[i * p + k] * dy[a * p + k];
                xn[i] = v;
            }
            memcpy(dxa, xn, sizeof(double) * n);
        }
        st[0] = (double)(t + 1);
    }
    return 0;
}
