"""The EKF's predict and correct, compiled (numba): the same numbers as the numpy path.

robot_localization's ekf.cpp does a predict and a correct in 15 dimensions per measurement;
from Python numpy each is a dozen small array calls whose overhead (not the arithmetic)
costs ~100 µs a measurement. These kernels do the same steps in place on the state ``x`` and
covariance ``P``:

* :func:`predict`: the transfer function F(x, Δ) and its Jacobian J of
  :mod:`.motion_model` (the same entries), x ← F·x with roll/pitch/yaw wrapped as
  FilterUtilities::clampRotation, P ← J P Jᵀ + Δ·Q;
* :func:`correct`: the measured entries (update vector set and the value finite), their
  variances made positive and raised to 1e-9, the angle innovations wrapped to [-π, π), the
  Mahalanobis gate yᵀS⁻¹y < threshold², the gain K = P Hᵀ S⁻¹, x += K y and the Joseph form
  P = (I − KH) P (I − KH)ᵀ + K R Kᵀ, then the angles wrapped.

H is a selection matrix, so P Hᵀ and H P Hᵀ are slices of P and I − KH is I with K
subtracted from the measured columns (what :class:`.ekf._ExtendedKalmanFilter` computes with
numpy; tests/test_ekf_kernels.py holds the two to 1e-12). The products are plain loops that
skip zeros (J and I − KH are mostly identity) and S is inverted by Gauss-Jordan elimination
with partial pivoting, not through BLAS/LAPACK: scipy's OpenBLAS, which numba's ``@`` and
``np.linalg.inv`` call, wakes its thread pool on every call (no threads in core, and the wake
cost more than the arithmetic). ``cache=True`` keeps the compiled code between runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from core.estimation.robot_localization.state import MIN_VARIANCE, STATE_SIZE

N = STATE_SIZE
_ANGLE_INDICES = (3, 4, 5)
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _clamp_rotation(a: float) -> float:
    """math.remainder(a, 2π) outside [-π, π] (state.wrap_angle)."""
    if -math.pi <= a <= math.pi:
        return a
    return a - TWO_PI * np.round(a / TWO_PI)


@njit(cache=True)
def _wrap_innovation(a: float) -> float:
    """np.remainder(a + π, 2π) − π (ekf.wrap_angles): [-π, π)."""
    r = (a + math.pi) % TWO_PI
    return r - math.pi


@njit(cache=True)
def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b, skipping the zeros of ``a``."""
    n, k = a.shape
    out = np.zeros((n, b.shape[1]))
    for i in range(n):
        for j in range(k):
            aij = a[i, j]
            if aij != 0.0:
                for c in range(b.shape[1]):
                    out[i, c] += aij * b[j, c]
    return out


@njit(cache=True)
def _matmul_bt(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b.T, skipping the zeros of ``b``."""
    n, m = a.shape[0], b.shape[0]
    out = np.zeros((n, m))
    for c in range(m):
        for j in range(b.shape[1]):
            bcj = b[c, j]
            if bcj != 0.0:
                for i in range(n):
                    out[i, c] += a[i, j] * bcj
    return out


@njit(cache=True)
def invert(s: np.ndarray) -> tuple[np.ndarray, bool]:
    """(S⁻¹, True) by Gauss-Jordan elimination with partial pivoting; (…, False) when S is
    singular (numpy.linalg.inv raises LinAlgError there)."""
    m = s.shape[0]
    a = s.copy()
    inv = np.eye(m)
    for col in range(m):
        pivot, best = col, abs(a[col, col])
        for r in range(col + 1, m):
            if abs(a[r, col]) > best:
                pivot, best = r, abs(a[r, col])
        if best == 0.0 or not math.isfinite(best):
            return inv, False
        if pivot != col:
            for c in range(m):
                a[col, c], a[pivot, c] = a[pivot, c], a[col, c]
                inv[col, c], inv[pivot, c] = inv[pivot, c], inv[col, c]
        d = a[col, col]
        for c in range(m):
            a[col, c] /= d
            inv[col, c] /= d
        for r in range(m):
            if r != col:
                f = a[r, col]
                if f != 0.0:
                    for c in range(m):
                        a[r, c] -= f * a[col, c]
                        inv[r, c] -= f * inv[col, c]
    return inv, True


@njit(cache=True)
def transfer_matrices(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, J): motion_model.transfer_function and transfer_jacobian, entry for entry."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    r00, r01, r02 = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    r10, r11, r12 = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    r20, r21, r22 = -sp, cp * sr, cp * cr
    f = np.eye(N)
    half = 0.5 * dt * dt
    f[0, 6], f[0, 7], f[0, 8] = r00 * dt, r01 * dt, r02 * dt
    f[1, 6], f[1, 7], f[1, 8] = r10 * dt, r11 * dt, r12 * dt
    f[2, 6], f[2, 7], f[2, 8] = r20 * dt, r21 * dt, r22 * dt
    f[0, 12], f[0, 13], f[0, 14] = r00 * half, r01 * half, r02 * half
    f[1, 12], f[1, 13], f[1, 14] = r10 * half, r11 * half, r12 * half
    f[2, 12], f[2, 13], f[2, 14] = r20 * half, r21 * half, r22 * half
    tp = sp / cp
    f[3, 9] = dt
    f[3, 10] = sr * tp * dt
    f[3, 11] = cr * tp * dt
    f[4, 10] = cr * dt
    f[4, 11] = -sr * dt
    f[5, 10] = sr / cp * dt
    f[5, 11] = cr / cp * dt
    f[6, 12] = dt
    f[7, 13] = dt
    f[8, 14] = dt
    j = f.copy()
    ux = x[6] * dt + x[12] * half
    uy = x[7] * dt + x[13] * half
    uz = x[8] * dt + x[14] * half
    a, b = -uz, uy
    j[0, 3] = (cy * sp * sr - sy * cr) * a + (cy * sp * cr + sy * sr) * b
    j[1, 3] = (sy * sp * sr + cy * cr) * a + (sy * sp * cr - cy * sr) * b
    j[2, 3] = cp * sr * a + cp * cr * b
    wz = sr * uy + cr * uz
    px, pz = cp * wz - sp * ux, -sp * wz - cp * ux
    j[0, 4] = cy * px
    j[1, 4] = sy * px
    j[2, 4] = pz
    rux = cy * cp * ux + (cy * sp * sr - sy * cr) * uy + (cy * sp * cr + sy * sr) * uz
    ruy = sy * cp * ux + (sy * sp * sr + cy * cr) * uy + (sy * sp * cr - cy * sr) * uz
    j[0, 5] = -ruy
    j[1, 5] = rux
    j[2, 5] = 0.0
    vp, vy = x[10], x[11]
    cp2 = cp * cp
    j[3, 3] = 1.0 + (cr * tp * vp - sr * tp * vy) * dt
    j[3, 4] = (sr * vp + cr * vy) / cp2 * dt
    j[4, 3] = (-sr * vp - cr * vy) * dt
    j[5, 3] = (cr * vp - sr * vy) / cp * dt
    j[5, 4] = (sr * vp + cr * vy) * sp / cp2 * dt
    return f, j


@njit(cache=True)
def predict(x: np.ndarray, p: np.ndarray, q: np.ndarray, dt: float) -> None:
    """Ekf::predict in place: x ← F x (angles wrapped), P ← J P Jᵀ + Δ·Q."""
    f, j = transfer_matrices(x, dt)
    moved = np.zeros(N)
    for i in range(N):
        for k in range(N):
            if f[i, k] != 0.0:
                moved[i] += f[i, k] * x[k]
    for i in range(N):
        x[i] = moved[i]
    for i in _ANGLE_INDICES:
        x[i] = _clamp_rotation(x[i])
    out = _matmul_bt(_matmul(j, p), j)
    for r in range(N):
        for c in range(N):
            p[r, c] = out[r, c] + dt * q[r, c]


@njit(cache=True)
def correct(x: np.ndarray, p: np.ndarray, values: np.ndarray, covariance: np.ndarray,
            update_vector: np.ndarray, threshold: float) -> int:
    """Ekf::correct in place. Returns 1 when fused, 0 with nothing to fuse, -1 when the
    Mahalanobis gate refused it, -2 when S is singular (x and P then unchanged)."""
    m = 0
    idx = np.empty(N, dtype=np.int64)
    for i in range(N):
        if update_vector[i] and math.isfinite(values[i]):
            idx[m] = i
            m += 1
    if m == 0:
        return 0
    idx = idx[:m]
    r = np.empty((m, m))
    s = np.empty((m, m))
    y = np.empty(m)
    for a in range(m):
        ia = idx[a]
        for b in range(m):
            r[a, b] = covariance[ia, idx[b]]
        d = r[a, a]
        if d < MIN_VARIANCE:
            r[a, a] = max(abs(d), MIN_VARIANCE)
        innovation = values[ia] - x[ia]
        if 3 <= ia <= 5:
            innovation = _wrap_innovation(innovation)
        y[a] = innovation
    for a in range(m):
        for b in range(m):
            s[a, b] = p[idx[a], idx[b]] + r[a, b]
    si, ok = invert(s)
    if not ok:
        return -2
    squared = 0.0
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += si[a, b] * y[b]
        squared += y[a] * acc
    if squared >= threshold * threshold:
        return -1
    pht = np.empty((N, m))
    for i in range(N):
        for a in range(m):
            pht[i, a] = p[i, idx[a]]
    k = _matmul(pht, si)
    for i in range(N):
        acc = 0.0
        for a in range(m):
            acc += k[i, a] * y[a]
        x[i] += acc
    i_kh = np.eye(N)
    for a in range(m):
        col = idx[a]
        for i in range(N):
            i_kh[i, col] -= k[i, a]
    out = _matmul_bt(_matmul(i_kh, p), i_kh) + _matmul_bt(_matmul(k, r), k)
    for i in range(N):
        for c in range(N):
            p[i, c] = out[i, c]
    for i in _ANGLE_INDICES:
        x[i] = _clamp_rotation(x[i])
    return 1
