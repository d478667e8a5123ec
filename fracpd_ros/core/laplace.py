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
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.gains import Term

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

TALBOT_NODES = 24
"""Contour points; double precision supports about 0.6·24 ≈ 14 digits."""

_K = np.arange(1, TALBOT_NODES)
_THETA = _K * np.pi / TALBOT_NODES
_COT = 1.0 / np.tan(_THETA)
_CONTOUR = _THETA * (_COT + 1j)  # s(θ) / r
_JACOBIAN = 1.0 + 1j * (_THETA + (_THETA * _COT - 1.0) * _COT)  # ds/dθ · 1/(r i)
_POLE_IMAG_TOL = 1e-6
_POLE_MERGE_TOL = 1e-5
_NEWTON_ITERATIONS = 80
_MAX_NUMERATOR_POWER = 3.0
_DOUBLE_POLE_GAP = 1e-3
"""Closer poles than this have ill-conditioned residues: left to the contour instead."""


def _power(s: ComplexArray, exponent: float) -> ComplexArray:
    """Principal branch s^a (s ≠ 0)."""
    return np.exp(exponent * np.log(s))


def _evaluate(terms: Sequence[Term], s: ComplexArray) -> ComplexArray:
    total = np.zeros_like(s)
    for term in terms:
        total = total + term.gain * _power(s, term.order)
    return total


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
            if not (np.isfinite(term.gain) and 0.0 <= term.order <= 2.0):  # noqa: PLR2004
                msg = f"controller term {term!r}: gain must be finite, order in [0, 2]"
                raise CoreError(msg)
        self.controller_terms = tuple(controller_terms)
        self.characteristic = (Term(1.0, 2.0), Term(1.0, 0.0), *self.controller_terms)
        self._derivative = tuple(
            Term(t.gain * t.order, t.order - 1.0) for t in self.characteristic if t.order != 0.0
        )
        self.poles = self._principal_zeros()

    def controller(self, s: ComplexArray) -> ComplexArray:
        """G_c,ad(s) = 1 + Σ c_i s^{a_i}."""
        return 1.0 + _evaluate(self.controller_terms, s)

    def characteristic_value(self, s: ComplexArray) -> ComplexArray:
        """D(s)."""
        return _evaluate(self.characteristic, s)

    @property
    def stable(self) -> bool:
        """No zero of D on the principal sheet with Re p >= 0."""
        return bool(np.all(self.poles.real < 0.0))

    def _principal_zeros(self) -> ComplexArray:
        """Zeros of D with |arg s| < π, by Newton's method in w = log s from a grid."""
        real = np.linspace(-4.0, 4.0, 17)
        imag = np.linspace(0.02, np.pi - 0.02, 14)
        w = (real[:, None] + 1j * imag[None, :]).ravel()
        with np.errstate(all="ignore"):
            for _ in range(_NEWTON_ITERATIONS):
                s = np.exp(w)
                step = _evaluate(self.characteristic, s) / (_evaluate(self._derivative, s) * s)
                step = np.where(np.isfinite(step), step, 0.0)
                w = w - np.clip(step.real, -1.0, 1.0) - 1j * np.clip(step.imag, -1.0, 1.0)
            s = np.exp(w)
            residual = np.abs(_evaluate(self.characteristic, s))
        found = s[(residual < 1e-10 * (1.0 + np.abs(s) ** 2)) & (np.abs(w.imag) < np.pi)]
        zeros: list[complex] = []
        for root in found[np.argsort(-found.imag)]:
            if all(abs(root - z) > _POLE_MERGE_TOL * max(1.0, abs(z)) for z in zeros):
                zeros.append(complex(root))
        upper = [z for z in zeros if z.imag >= 0.0]
        both = upper + [z.conjugate() for z in upper if z.imag > _POLE_IMAG_TOL * max(1.0, abs(z))]
        return np.array(both, dtype=np.complex128)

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
        for numerator in numerators:
            for term in numerator:
                if not (-1.0 <= term.order < _MAX_NUMERATOR_POWER):
                    msg = f"numerator term {term!r}: order must be in [-1, 3)"
                    raise CoreError(msg)
        t = np.asarray(time, dtype=np.float64)
        outputs = [np.zeros_like(t) for _ in numerators]
        positive = t > 0.0
        if not np.any(positive):
            return outputs
        tp = t[positive]
        s, weights = _talbot_grid(tp)
        powers = _Powers(s)
        characteristic = powers.evaluate(self.characteristic)
        # Complex poles whose residues are well conditioned (no near-double pole).
        poles = self.poles[np.abs(self.poles.imag) > _POLE_IMAG_TOL]
        if poles.size and _near_double(poles):
            poles = poles[:0]
        pole_terms = np.exp(np.outer(tp, poles))
        for numerator, out in zip(numerators, outputs, strict=True):
            step = sum(term.gain for term in numerator if term.order == -1.0)
            impulse = sum(term.gain for term in numerator if term.order == 2.0)  # noqa: PLR2004
            residues = _evaluate(numerator, poles) / _evaluate(self._derivative, poles)
            remainder = powers.evaluate(numerator) / characteristic - impulse - step / s
            for pole, residue in zip(poles, residues, strict=True):
                remainder -= residue / (s - pole)
            value = (weights * remainder).real.sum(axis=1) + step
            if poles.size:
                value += (pole_terms @ residues).real
            out[positive] = value
        return outputs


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

    def evaluate(self, terms: Sequence[Term]) -> ComplexArray:
        total = np.zeros_like(self._s)
        for term in terms:
            total += term.gain * self(term.order)
        return total


def _near_double(poles: ComplexArray) -> bool:
    gaps = np.abs(poles[:, None] - poles[None, :]) + np.eye(poles.size)
    return bool(np.any(gaps < _DOUBLE_POLE_GAP))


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
