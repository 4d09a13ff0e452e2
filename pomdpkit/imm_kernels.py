"""Compiled (numba) IMM cycle: :meth:`IMM.predict` and :meth:`IMM.update_and_score` of ``imm.py`` as loops over
the tracks, for any number of tracks n, models M, state size d and measurement size m.

The equations are ``imm.py``'s, step for step (mixing, each model's prediction, each model's Kalman update in
Joseph form, the mode probabilities reweighted by each model's likelihood). Two things differ in how they are
computed, not in what: S^-1 goes through a Cholesky factor of the innovation covariance S (numpy's path solves
with LU), and small products are summed in index order (numpy's go through BLAS). So the two paths agree to
rounding (the tests hold them to 1e-9 relative over random tracks), not bit for bit. A tracker steps a few cars a
few hundred times an episode; numpy's ~40 calls of a few microseconds each per cycle were half of a SUMO episode's
CPU time under the TTC rule, which this removes.

:func:`imm_update` returns ``ok`` False, having written nothing it promises, when some S is not positive definite;
the caller then takes numpy's path, which raises or copes as numpy does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_LOG_2PI = math.log(2.0 * math.pi)


@njit(cache=True)
def imm_predict(means, covs, mu, switching, F, Q):
    """Mixing, then each model's prediction. means (n, M, d), covs (n, M, d, d), mu (n, M), switching (M, M),
    F and Q (M, d, d). Returns the predicted means, covariances and mode probabilities (new arrays)."""
    n, M, d = means.shape
    out_means, out_covs, out_mu = np.empty_like(means), np.empty_like(covs), np.empty_like(mu)
    weights = np.empty(M)
    mixed_mean, mixed_cov, half = np.empty(d), np.empty((d, d)), np.empty((d, d))
    for t in range(n):
        for j in range(M):
            predicted = 0.0
            for i in range(M):
                weights[i] = mu[t, i] * switching[i, j]
                predicted += weights[i]
            for i in range(M):  # a model with zero predicted probability gets the plain average
                weights[i] = weights[i] / predicted if predicted > 0.0 else 1.0 / M
            out_mu[t, j] = predicted
            for a in range(d):
                total = 0.0
                for i in range(M):
                    total += weights[i] * means[t, i, a]
                mixed_mean[a] = total
            for a in range(d):
                for b in range(d):
                    total = 0.0
                    for i in range(M):
                        spread_a, spread_b = means[t, i, a] - mixed_mean[a], means[t, i, b] - mixed_mean[b]
                        total += weights[i] * (covs[t, i, a, b] + spread_a * spread_b)
                    mixed_cov[a, b] = total
            _symmetrize(mixed_cov)
            for a in range(d):
                total = 0.0
                for b in range(d):
                    total += F[j, a, b] * mixed_mean[b]
                out_means[t, j, a] = total
            for a in range(d):  # half = F P
                for b in range(d):
                    total = 0.0
                    for k in range(d):
                        total += F[j, a, k] * mixed_cov[k, b]
                    half[a, b] = total
            for a in range(d):  # F P F^T + Q
                for b in range(d):
                    total = 0.0
                    for k in range(d):
                        total += half[a, k] * F[j, b, k]
                    out_covs[t, j, a, b] = total + Q[j, a, b]
            _symmetrize(out_covs[t, j])
    return out_means, out_covs, out_mu


@njit(cache=True, inline="always")
def _symmetrize(m):
    d = m.shape[0]
    for a in range(d):
        for b in range(a + 1, d):
            value = 0.5 * (m[a, b] + m[b, a])
            m[a, b] = value
            m[b, a] = value


@njit(cache=True, inline="always")
def _cholesky(S, L):
    """L (lower) with L L^T = S; False when S is not positive definite."""
    m = S.shape[0]
    for a in range(m):
        for b in range(a + 1):
            total = S[a, b]
            for k in range(b):
                total -= L[a, k] * L[b, k]
            if a == b:
                if not total > 0.0:
                    return False
                L[a, a] = math.sqrt(total)
            else:
                L[a, b] = total / L[b, b]
        for b in range(a + 1, m):
            L[a, b] = 0.0
    return True


@njit(cache=True, inline="always")
def _solve_cholesky(L, x):
    """x <- S^-1 x in place, S = L L^T (forward, then backward substitution)."""
    m = L.shape[0]
    for a in range(m):
        total = x[a]
        for k in range(a):
            total -= L[a, k] * x[k]
        x[a] = total / L[a, a]
    for a in range(m - 1, -1, -1):
        total = x[a]
        for k in range(a + 1, m):
            total -= L[k, a] * x[k]
        x[a] = total / L[a, a]


@njit(cache=True)
def imm_update(means, covs, mu, z, R, H):
    """Each model's Kalman update on measurement ``z`` (n, m) with noise ``R`` (n or 1, M or 1, m, m: an axis of
    length 1 is shared), ``H`` (M, m, d), then the mode probabilities reweighted. Returns (ok, means, covs, mu,
    log-likelihood of each track's z (n,))."""
    n, M, d = means.shape
    m = z.shape[1]
    per_track, per_model = R.shape[0] > 1, R.shape[1] > 1
    out_means, out_covs, out_mu = np.empty_like(means), np.empty_like(covs), np.empty_like(mu)
    score, log_lik = np.empty(n), np.empty(M)
    innovation, S, L = np.empty(m), np.empty((m, m)), np.empty((m, m))
    PHt, gain, column = np.empty((d, m)), np.empty((d, m)), np.empty(m)
    I_KH, half, KR = np.empty((d, d)), np.empty((d, d)), np.empty((d, m))
    for t in range(n):
        for j in range(M):
            P, noise_R = covs[t, j], R[t if per_track else 0, j if per_model else 0]
            for a in range(m):
                total = 0.0
                for b in range(d):
                    total += H[j, a, b] * means[t, j, b]
                innovation[a] = z[t, a] - total
            for a in range(d):  # P H^T
                for b in range(m):
                    total = 0.0
                    for k in range(d):
                        total += P[a, k] * H[j, b, k]
                    PHt[a, b] = total
            for a in range(m):  # S = H P H^T + R
                for b in range(m):
                    total = 0.0
                    for k in range(d):
                        total += H[j, a, k] * PHt[k, b]
                    S[a, b] = total + noise_R[a, b]
            if not _cholesky(S, L):
                return False, out_means, out_covs, out_mu, score
            for a in range(d):  # gain = P H^T S^-1, a row at a time (S symmetric)
                for b in range(m):
                    column[b] = PHt[a, b]
                _solve_cholesky(L, column)
                for b in range(m):
                    gain[a, b] = column[b]
            for a in range(d):
                total = 0.0
                for b in range(m):
                    total += gain[a, b] * innovation[b]
                out_means[t, j, a] = means[t, j, a] + total
            for a in range(d):  # I - K H
                for b in range(d):
                    total = 0.0
                    for k in range(m):
                        total += gain[a, k] * H[j, k, b]
                    I_KH[a, b] = (1.0 if a == b else 0.0) - total
            for a in range(d):  # (I - K H) P
                for b in range(d):
                    total = 0.0
                    for k in range(d):
                        total += I_KH[a, k] * P[k, b]
                    half[a, b] = total
            for a in range(d):  # K R
                for b in range(m):
                    total = 0.0
                    for k in range(m):
                        total += gain[a, k] * noise_R[k, b]
                    KR[a, b] = total
            for a in range(d):  # (I - K H) P (I - K H)^T + K R K^T
                for b in range(d):
                    total, noise = 0.0, 0.0
                    for k in range(d):
                        total += half[a, k] * I_KH[b, k]
                    for k in range(m):
                        noise += KR[a, k] * gain[b, k]
                    out_covs[t, j, a, b] = total + noise
            _symmetrize(out_covs[t, j])
            for a in range(m):
                column[a] = innovation[a]
            _solve_cholesky(L, column)
            mahalanobis, log_det = 0.0, 0.0
            for a in range(m):
                mahalanobis += innovation[a] * column[a]
                log_det += 2.0 * math.log(L[a, a])
            log_lik[j] = -0.5 * (mahalanobis + log_det + m * _LOG_2PI)
        peak = -np.inf
        for j in range(M):
            joint = (math.log(mu[t, j]) if mu[t, j] > 0.0 else -np.inf) + log_lik[j]
            out_mu[t, j] = joint
            peak = max(peak, joint)
        total = 0.0
        for j in range(M):
            out_mu[t, j] = math.exp(out_mu[t, j] - peak)
            total += out_mu[t, j]
        for j in range(M):
            out_mu[t, j] /= total
        score[t] = peak + math.log(total)
    return True, out_means, out_covs, out_mu, score
