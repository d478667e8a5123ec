"""Exact continuous-time responses of the fractional closed loop by Laplace inversion.

The dimensionless loop of Eqs. 18–19 has the characteristic function
D(s) = s² + G_c,ad(s), G_c,ad(s) = 1 + Σ c_i s^{a_i} (Eqs. 16–17), whose
fractional powers put a branch cut on the negative real axis. A response
L^{-1}[N(s)/D(s)](t) is computed as

* the residues at the principal-sheet zeros p of D, Σ N(p)/D'(p) e^{pt}
  (complex poles only: they are the ones a Talbot contour can miss at large t),
* the residue at s = 0 of an N(s) that has a 1/s term, times 1(t),
* plus the fixed-Talbot inversion (Abate & Valkó 2004) of what remains, which
  is analytic off the cut and is inverted to about 1e-10 relative accuracy.

No time stepping is involved, so the fractional operators are exact; a value
at any t > 0 costs one vectorised evaluation at ``TALBOT_NODES`` points.

:class:`FractionalLoop` is one loop; :class:`LoopBatch` is many loops that
share the orders a_i (a map over gains), through the same pole search,
residues and contour code with a leading batch axis. What remains after the
poles are taken out is the branch-cut integral ∫ ρ(x) e^{−xt} dx (plus real
poles), smooth in ln t, so a batch may invert it at nodes spaced
``REMAINDER_LOG_STEP`` in ln t and interpolate, while the pole part stays
exact at every t.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import checks
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.gains import Term

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from fracpd_ros.aliases import BoolArray, ComplexArray, FloatArray, IntArray


TALBOT_NODES = 24
"""Contour points; double precision supports about 0.6·24 ≈ 14 digits."""
REMAINDER_LOG_STEP = 0.05
"""Spacing in ln t of the nodes at which :meth:`LoopBatch.inverses` inverts the
pole-free remainder before cubic interpolation (errors below 1e-6 of a unit step)."""

_K = np.arange(1, TALBOT_NODES)
_THETA = _K * np.pi / TALBOT_NODES
_COT = 1.0 / np.tan(_THETA)
_CONTOUR = _THETA * (_COT + 1j)  # s(θ) / r
_JACOBIAN = 1.0 + 1j * (_THETA + (_THETA * _COT - 1.0) * _COT)  # ds/dθ · 1/(r i)
_POLE_IMAG_TOL = 1e-6
_POLE_MERGE_TOL = 1e-5
_NEAR_DOUBLE_GAP = 1e-3
_MARGINAL_DAMPING = 1e-12
"""A zero with Re p >= −1e-12 |p| is on the imaginary axis to rounding: not stable."""
_NEWTON_ITERATIONS = 80
_MAX_NUMERATOR_POWER = 3.0
_MAX_ORDER = 2.0
# Newton starts in w = log s: a grid over the principal sheet (any loop), and a
# few points for a batch whose upper-half-plane zero is known to be unique.
_SEARCH_STARTS = (
    np.linspace(-4.0, 4.0, 17)[:, None] + 1j * np.linspace(0.02, np.pi - 0.02, 14)[None, :]
).ravel()
_FAST_STARTS = (
    np.log([0.1, 0.5, 2.0, 8.0])[:, None] + 1j * np.array([0.8, 1.7, 2.6, 3.08])[None, :]
).ravel()
_FAST_NEWTON_ITERATIONS = 20
_NO_POLE = -1.0
"""Stands in for a pole that is not subtracted (residue 0): never on a Talbot contour."""


def _power(s: ComplexArray, exponent: float) -> ComplexArray:
    """Principal branch s^a (s ≠ 0)."""
    return np.exp(exponent * np.log(s))


@dataclass(frozen=True)
class TermBatch:
    """B functions Σ_i g_{b,i} s^{a_i} of s that share the powers a_i.

    Parameters
    ----------
    orders : tuple of float
        The powers a_i, shape ``(m,)``.
    gains : numpy.ndarray
        The coefficients g_{b,i}, finite, shape ``(B, m)``: row b is member b.

    """

    orders: tuple[float, ...]
    gains: FloatArray

    def __post_init__(self) -> None:
        """Check the shapes and that every order and gain is finite; freeze the gains."""
        orders = tuple(checks.finite("order", a) for a in self.orders)
        gains = np.array(self.gains, dtype=np.float64)
        if gains.ndim != 2 or gains.shape[1] != len(orders):  # noqa: PLR2004
            msg = f"gains: shape {gains.shape} must be (B, {len(orders)}) for orders {orders}"
            raise CoreError(msg)
        if not np.all(np.isfinite(gains)):
            msg = "gains: must all be finite"
            raise CoreError(msg)
        gains.flags.writeable = False
        object.__setattr__(self, "orders", orders)
        object.__setattr__(self, "gains", gains)

    @classmethod
    def from_terms(cls, terms: Sequence[Term]) -> TermBatch:
        """The batch of one member, Σ gain·s^order over ``terms``."""
        return cls(tuple(t.order for t in terms), np.array([[t.gain for t in terms]]))

    @property
    def size(self) -> int:
        """Number of members B."""
        return int(self.gains.shape[0])

    def at(self, s: ComplexArray) -> ComplexArray:
        """Values at ``s`` of shape ``(B, ...)``, row b with member b's gains."""
        total = np.zeros_like(s)
        column = (-1,) + (1,) * (s.ndim - 1)
        for order, gain in zip(self.orders, self.gains.T, strict=True):
            total = total + gain.reshape(column) * _power(s, order)
        return total

    def derivative(self) -> TermBatch:
        """d/ds: g a s^{a−1} for each a ≠ 0."""
        keep = [i for i, order in enumerate(self.orders) if order != 0.0]
        orders = np.array(self.orders)[keep]
        return TermBatch(tuple(orders - 1.0), self.gains[:, keep] * orders)

    def shifted(self, power: float) -> TermBatch:
        """The batch times s^power."""
        return TermBatch(tuple(a + power for a in self.orders), self.gains)

    def coefficient(self, order: float) -> FloatArray:
        """Σ of the gains of power ``order``, shape ``(B,)``."""
        mask = np.array([a == order for a in self.orders], dtype=bool)
        return np.asarray(self.gains[:, mask].sum(axis=1), dtype=np.float64)

    def rows(self, index: npt.ArrayLike) -> TermBatch:
        """The members selected by ``index`` (boolean mask or integers)."""
        return TermBatch(self.orders, self.gains[np.asarray(index)].reshape(-1, len(self.orders)))


def _check_orders(name: str, terms: TermBatch, low: float, high: float, *, high_open: bool) -> None:
    for order in terms.orders:
        if not (low <= order and (order < high if high_open else order <= high)):
            bracket = ")" if high_open else "]"
            msg = f"{name} term of order {order!r}: order must be in [{low:g}, {high:g}{bracket}"
            raise CoreError(msg)


def _numerator(terms: TermBatch, size: int) -> TermBatch:
    _check_orders("numerator", terms, -1.0, _MAX_NUMERATOR_POWER, high_open=True)
    if terms.size != size:
        msg = f"numerator: has {terms.size} members, the loops {size}"
        raise CoreError(msg)
    return terms


def _newton(
    characteristic: TermBatch, start: ComplexArray, iterations: int
) -> tuple[ComplexArray, BoolArray]:
    """Newton's method for D(s) = 0 in w = log s from ``start`` of shape ``(B, K)``.

    Returns the end points s and which of them are zeros with |arg s| < π.
    """
    derivative = characteristic.derivative()
    w = start
    with np.errstate(all="ignore"):
        for _ in range(iterations):
            s = np.exp(w)
            step = characteristic.at(s) / (derivative.at(s) * s)
            step = np.where(np.isfinite(step), step, 0.0)
            w = w - np.clip(step.real, -1.0, 1.0) - 1j * np.clip(step.imag, -1.0, 1.0)
        s = np.exp(w)
        residual = np.abs(characteristic.at(s))
    return s, (residual < 1e-10 * (1.0 + np.abs(s) ** 2)) & (np.abs(w.imag) < np.pi)


def _principal_zeros(characteristic: TermBatch) -> ComplexArray:
    """Zeros of one D with |arg s| < π, by Newton's method in w = log s from a grid."""
    s, converged = _newton(characteristic, _SEARCH_STARTS[np.newaxis], _NEWTON_ITERATIONS)
    found = s[0][converged[0]]
    zeros: list[complex] = []
    for root in found[np.argsort(-found.imag)]:
        if all(abs(root - z) > _POLE_MERGE_TOL * max(1.0, abs(z)) for z in zeros):
            zeros.append(complex(root))
    upper = [z for z in zeros if z.imag >= 0.0]
    both = upper + [z.conjugate() for z in upper if z.imag > _POLE_IMAG_TOL * max(1.0, abs(z))]
    return np.array(both, dtype=np.complex128)


def _unique_upper_zero(characteristic: TermBatch) -> BoolArray:
    """Members whose D has at most one zero with 0 < arg s < π (shape ``(B,)``).

    With all gains >= 0 and every fractional a_i on one side of 1, Im D on the
    cut s = r e^{±iπ} has one sign, so by the argument principle D has exactly
    two zeros on the principal sheet (as s² does): a conjugate pair, or two
    real ones when all the fractional gains vanish.
    """
    orders = np.array(characteristic.orders)
    fractional = orders[orders != np.round(orders)]
    one_side = bool(np.all(fractional < 1.0) or np.all(fractional > 1.0))
    return np.asarray(one_side & np.all(characteristic.gains >= 0.0, axis=1), dtype=bool)


def _batch_zeros(characteristic: TermBatch) -> ComplexArray:
    """Principal-sheet zeros of each member, shape ``(B, P)`` padded with NaN.

    Where the upper zero is unique (:func:`_unique_upper_zero`) and clear of
    the real axis, a few Newton starts find it; every other member gets the
    full grid search of :func:`_principal_zeros`.
    """
    size = characteristic.size
    upper = np.full(size, np.nan, dtype=np.complex128)
    fast = np.flatnonzero(_unique_upper_zero(characteristic))
    if fast.size:
        start = np.broadcast_to(_FAST_STARTS, (fast.size, _FAST_STARTS.size))
        s, converged = _newton(characteristic.rows(fast), start, _FAST_NEWTON_ITERATIONS)
        # A nearly double zero (a pair closer than the near-double gap) is
        # ill-conditioned: leave it to the full search, as a single loop would.
        hit = converged & (s.imag > np.maximum(_POLE_IMAG_TOL * np.abs(s), _NEAR_DOUBLE_GAP))
        first = np.argmax(hit, axis=1)
        found = hit[np.arange(fast.size), first]
        upper[fast[found]] = s[np.arange(fast.size), first][found]
    searched = np.flatnonzero(np.isnan(upper))
    zeros = [_principal_zeros(characteristic.rows([b])) for b in searched]
    poles = np.full((size, max([2, *(z.size for z in zeros)])), np.nan, dtype=np.complex128)
    poles[:, 0] = upper
    poles[:, 1] = upper.conjugate()
    for b, z in zip(searched, zeros, strict=True):
        poles[b, : z.size] = z
    return poles


def _is_stable(poles: ComplexArray) -> BoolArray:
    """Members (rows of ``poles``, NaN = none) with every zero in Re s < 0."""
    damped = poles.real < -_MARGINAL_DAMPING * np.abs(poles)
    return np.asarray(np.all(np.isnan(poles) | damped, axis=1), dtype=bool)


def _explicit(poles: ComplexArray) -> BoolArray:
    """Poles whose residues are subtracted: complex, and no near-double pole in the row."""
    candidate = np.abs(poles.imag) > _POLE_IMAG_TOL
    pair = candidate[:, :, None] & candidate[:, None, :] & ~np.eye(poles.shape[1], dtype=bool)
    gaps = np.abs(poles[:, :, None] - poles[:, None, :])
    near_double = np.any(pair & (gaps < _NEAR_DOUBLE_GAP), axis=(1, 2))
    return np.asarray(candidate & ~near_double[:, None], dtype=bool)


class _Powers:
    """s^a on a fixed complex grid, computed once per distinct order."""

    def __init__(self, s: ComplexArray) -> None:
        self._s = s
        self._log = np.log(s)
        self._cache: dict[float, ComplexArray] = {}

    def __call__(self, order: float) -> ComplexArray:
        value = self._cache.get(order)
        if value is None:
            if order == 0.0:
                value = np.ones_like(self._s)
            elif float(order).is_integer():
                value = self._s ** int(order)
            else:
                value = np.exp(order * self._log)
            self._cache[order] = value
        return value

    def combine(self, terms: TermBatch) -> ComplexArray:
        """Σ_i g_{b,i} s^{a_i} on the grid, shape ``(B, *grid)``."""
        total = np.zeros((terms.size, *self._s.shape), dtype=np.complex128)
        expand = (slice(None),) + (np.newaxis,) * self._s.ndim
        for order, gain in zip(terms.orders, terms.gains.T, strict=True):
            total += gain[expand] * self(order)
        return total


def _remainders(
    characteristic: TermBatch,
    numerators: Sequence[TermBatch],
    poles: ComplexArray,
    residues: Sequence[ComplexArray],
    time: FloatArray,
) -> list[FloatArray]:
    """Talbot inversion of N/D − Σ r/(s − p) − step/s − impulse, plus the step; ``(B, N)`` each."""
    s, weights = _talbot_grid(time)
    powers = _Powers(s)
    characteristic_values = powers.combine(characteristic)
    values = []
    for numerator, numerator_residues in zip(numerators, residues, strict=True):
        step = numerator.coefficient(-1.0)[:, None, None]
        impulse = numerator.coefficient(2.0)[:, None, None]
        remainder = powers.combine(numerator) / characteristic_values - impulse - step / s
        for pole, residue in zip(poles.T, numerator_residues.T, strict=True):
            remainder -= residue[:, None, None] / (s - pole[:, None, None])
        values.append((weights * remainder).real.sum(axis=-1) + step[:, :, 0])
    return values


def _log_stencils(time: FloatArray, log_step: float) -> tuple[FloatArray, IntArray, FloatArray]:
    """Nodes spaced ``log_step`` in ln t around ``time``, and cubic Lagrange stencils.

    Returns the nodes (J,), and for each time the four node indices and weights
    (N, 4) such that f(t) ≈ Σ weight·f(node).
    """
    u = np.log(time)
    first = float(u.min()) - log_step
    x = (u - first) / log_step
    count = int(np.ceil(float(x.max()))) + 3
    base = np.clip(np.floor(x).astype(np.int64), 1, count - 3)
    f = (x - base)[:, None]
    weights = np.hstack(
        (
            -f * (f - 1.0) * (f - 2.0) / 6.0,
            (f + 1.0) * (f - 1.0) * (f - 2.0) / 2.0,
            -(f + 1.0) * f * (f - 2.0) / 2.0,
            (f + 1.0) * f * (f - 1.0) / 6.0,
        )
    )
    nodes = np.exp(first + log_step * np.arange(count))
    return nodes, base[:, None] + np.arange(-1, 3), weights


def _invert(
    characteristic: TermBatch,
    poles: ComplexArray,
    numerators: Sequence[TermBatch],
    time: FloatArray,
    log_step: float | None,
) -> list[FloatArray]:
    """L^{-1}[N_b/D_b](t) for t > 0 of shape (N,), per member: ``(B, N)`` per numerator.

    The pole part is exact at every t; the remainder is inverted at every t
    (``log_step`` None) or at log-spaced nodes and interpolated.
    """
    derivative = characteristic.derivative()
    explicit = _explicit(poles)
    subtracted = np.where(explicit, poles, _NO_POLE)
    residues = [
        np.where(explicit, numerator.at(subtracted) / derivative.at(subtracted), 0.0)
        for numerator in numerators
    ]
    if log_step is None:
        remainders = _remainders(characteristic, numerators, subtracted, residues, time)
    else:
        nodes, index, weights = _log_stencils(time, log_step)
        at_nodes = _remainders(characteristic, numerators, subtracted, residues, nodes)
        remainders = [np.einsum("bnk,nk->bn", r[:, index], weights) for r in at_nodes]
    pole_terms = np.exp(subtracted[:, :, None] * time[None, None, :])
    values = []
    for remainder, numerator_residues in zip(remainders, residues, strict=True):
        pole_part = np.zeros(remainder.shape, dtype=np.complex128)
        for terms, residue in zip(pole_terms.transpose(1, 0, 2), numerator_residues.T, strict=True):
            pole_part += terms * residue[:, None]
        values.append(remainder + pole_part.real)
    return values


def _times(time: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
    t = np.asarray(time, dtype=np.float64)
    return t, t > 0.0


class FractionalLoop:
    """Dimensionless closed loop D(s) = s² + 1 + Σ c_i s^{a_i}.

    Parameters
    ----------
    controller_terms : sequence of Term
        The c_i s^{a_i} of G_c,ad(s) beyond its constant 1, with orders in [0, 2]
        (see :meth:`fracpd_ros.core.gains.Tuning.derivative_terms`).

    """

    def __init__(self, controller_terms: Sequence[Term]) -> None:
        for term in controller_terms:
            if not (np.isfinite(term.gain) and 0.0 <= term.order <= _MAX_ORDER):
                msg = f"controller term {term!r}: gain must be finite, order in [0, 2]"
                raise CoreError(msg)
        self.controller_terms = tuple(controller_terms)
        self.characteristic = (Term(1.0, 2.0), Term(1.0, 0.0), *self.controller_terms)
        self._characteristic = TermBatch.from_terms(self.characteristic)
        self.poles = _principal_zeros(self._characteristic)

    @property
    def stable(self) -> bool:
        """No zero of D on the principal sheet with Re p >= 0 (to rounding, −1e-12 |p|)."""
        return bool(_is_stable(self.poles[np.newaxis])[0])

    def inverse(self, numerator: Sequence[Term], time: npt.ArrayLike) -> FloatArray:
        """L^{-1}[N(s)/D(s)] at ``time`` (dimensionless), 0 for t <= 0.

        N(s) = Σ n_j s^{b_j} with b_j in [-1, 3): a 1/s term contributes its
        step n/D(0)·1(t); an s² term contributes a Dirac impulse at t = 0,
        which is left out (only t > 0 is evaluated).
        """
        return self.inverses((numerator,), time)[0]

    def inverses(
        self, numerators: Sequence[Sequence[Term]], time: npt.ArrayLike
    ) -> list[FloatArray]:
        """:meth:`inverse` of several numerators at once, sharing the contour work."""
        batches = [_numerator(TermBatch.from_terms(n), 1) for n in numerators]
        t, positive = _times(time)
        outputs = [np.zeros_like(t) for _ in numerators]
        if not np.any(positive):
            return outputs
        values = _invert(self._characteristic, self.poles[np.newaxis], batches, t[positive], None)
        for out, value in zip(outputs, values, strict=True):
            out[positive] = value[0]
        return outputs


class LoopBatch:
    """B dimensionless loops D_b(s) = s² + 1 + Σ_i c_{b,i} s^{a_i} that share the a_i.

    The batched form of :class:`FractionalLoop` (same pole search, residues
    and contour), for maps and searches over gains.

    Parameters
    ----------
    controller : TermBatch
        The c_{b,i} s^{a_i} of each member's G_c,ad(s) beyond its constant 1,
        orders in [0, 2].

    """

    def __init__(self, controller: TermBatch) -> None:
        _check_orders("controller", controller, 0.0, _MAX_ORDER, high_open=False)
        self.controller = controller
        ones = np.ones((controller.size, 2))
        self.characteristic = TermBatch(
            (2.0, 0.0, *controller.orders), np.hstack((ones, controller.gains))
        )
        self.poles = _batch_zeros(self.characteristic)
        """Principal-sheet zeros of each D_b, shape ``(B, P)``, NaN-padded."""

    @property
    def size(self) -> int:
        """Number of loops B."""
        return self.controller.size

    @property
    def stable(self) -> BoolArray:
        """Per loop, as :attr:`FractionalLoop.stable`, shape ``(B,)``."""
        return _is_stable(self.poles)

    def rows(self, index: npt.ArrayLike) -> LoopBatch:
        """The loops selected by ``index`` (boolean mask or integers), poles kept."""
        subset = copy.copy(self)
        subset.controller = self.controller.rows(index)
        subset.characteristic = self.characteristic.rows(index)
        subset.poles = self.poles[np.asarray(index)].reshape(subset.size, -1)
        return subset

    def inverses(
        self,
        numerators: Sequence[TermBatch],
        time: npt.ArrayLike,
        *,
        log_step: float | None = REMAINDER_LOG_STEP,
    ) -> list[FloatArray]:
        """L^{-1}[N_b(s)/D_b(s)] at ``time`` (dimensionless) for each loop, 0 for t <= 0.

        Parameters
        ----------
        numerators : sequence of TermBatch
            Each with B members and orders in [-1, 3), as in
            :meth:`FractionalLoop.inverse`.
        time : array_like
            Dimensionless times, shape ``(N,)``.
        log_step : float or None
            Spacing in ln t of the nodes at which the pole-free remainder is
            inverted and then interpolated (cubic); None inverts it at every t.

        Returns
        -------
        list of numpy.ndarray
            One ``(B, N)`` array per numerator.

        """
        batches = [_numerator(n, self.size) for n in numerators]
        step = None if log_step is None else checks.positive("log_step", log_step)
        t, positive = _times(time)
        if t.ndim != 1:
            msg = f"time: must be one-dimensional, got shape {t.shape}"
            raise CoreError(msg)
        outputs = [np.zeros((self.size, t.size)) for _ in numerators]
        if not np.any(positive):
            return outputs
        values = _invert(self.characteristic, self.poles, batches, t[positive], step)
        for out, value in zip(outputs, values, strict=True):
            out[:, positive] = value
        return outputs


def _talbot_grid(time: FloatArray) -> tuple[ComplexArray, ComplexArray]:
    """Contour points s (N, nodes) and weights such that f(t) ≈ Re Σ weight·F(s)."""
    r = 2.0 * TALBOT_NODES / (5.0 * time)
    # Column 0 is the contour's real point s = r, the rest s(θ_k) = r θ_k (cot θ_k + i).
    s = np.asarray(r[:, None] * np.concatenate(([1.0 + 0j], _CONTOUR))[None, :], np.complex128)
    weights = np.exp(time[:, None] * s) * np.concatenate(([0.5 + 0j], _JACOBIAN))[None, :]
    weights *= (r / TALBOT_NODES)[:, None]
    return s, weights


def talbot(transform: Callable[[ComplexArray], ComplexArray], time: npt.ArrayLike) -> FloatArray:
    """Fixed-Talbot inverse Laplace transform (Abate & Valkó 2004) at ``time`` > 0.

    ``transform`` maps a complex array to F(s) elementwise.
    """
    t = np.asarray(time, dtype=np.float64)
    if t.ndim != 1 or not np.all(t > 0.0):
        msg = "time: must be a one-dimensional array of times > 0"
        raise CoreError(msg)
    s, weights = _talbot_grid(t)
    return np.asarray((weights * transform(s)).real.sum(axis=1), dtype=np.float64)
