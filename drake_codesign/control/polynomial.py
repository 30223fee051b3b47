"""Sparse multivariate polynomials with exact coefficients and fast numpy evaluation.

A polynomial in ``n_vars`` variables is a list of monomials: row ``i`` of
``exponents`` holds the exponent of every variable in monomial ``i`` and
``coefficients[i]`` its coefficient. This is the storage format of the
certificate file (``[[exponents], coefficient]`` per term) and what the
tracking controller evaluates at every control step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MAX_DEGREE = 64
"""Highest total degree a term of a certificate file may have (the shipped ones have 3);
a larger one is refused as bad input rather than overflowing int64 or float64."""


@dataclass(frozen=True)
class SparsePolynomial:
    """p(z) = sum_i coefficients[i] * prod_j z[j] ** exponents[i, j].

    Attributes:
        exponents: (m, n_vars) non-negative integers.
        coefficients: (m,) floats.
    """

    exponents: np.ndarray
    coefficients: np.ndarray
    _max_degree: np.ndarray = field(init=False, repr=False, compare=False)
    _derivatives: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        exponents = np.asarray(self.exponents, dtype=np.int64)
        coefficients = np.asarray(self.coefficients, dtype=float).reshape(-1)
        if exponents.ndim != 2 or exponents.shape[0] != coefficients.shape[0]:
            raise ValueError(
                f"exponents {exponents.shape} and coefficients {coefficients.shape} do not match"
            )
        if np.any(exponents < 0):
            raise ValueError("exponents must be non-negative")
        exponents.setflags(write=False)
        coefficients.setflags(write=False)
        object.__setattr__(self, "exponents", exponents)
        object.__setattr__(self, "coefficients", coefficients)
        max_degree = exponents.max(axis=0) if exponents.size else np.zeros(exponents.shape[1], int)
        object.__setattr__(self, "_max_degree", max_degree)
        object.__setattr__(self, "_derivatives", [])  # filled by the first gradient call

    @property
    def n_vars(self) -> int:
        """Number of variables."""
        return self.exponents.shape[1]

    @property
    def degree(self) -> int:
        """Total degree (0 for the zero polynomial)."""
        return int(self.exponents.sum(axis=1).max()) if len(self.coefficients) else 0

    @staticmethod
    def zero(n_vars: int) -> SparsePolynomial:
        """The zero polynomial in ``n_vars`` variables."""
        return SparsePolynomial(np.zeros((0, n_vars), dtype=np.int64), np.zeros(0))

    def __call__(self, z: np.ndarray) -> np.ndarray | float:
        """Evaluates at ``z`` of shape (..., n_vars); returns shape (...), a float for one point."""
        z = np.asarray(z, dtype=float)
        if z.shape[-1] != self.n_vars:
            raise ValueError(f"expected {self.n_vars} variables, got shape {z.shape}")
        # powers[..., j, d] = z[..., j] ** d, built by repeated multiplication (exact integers).
        degree = int(self._max_degree.max()) if self._max_degree.size else 0
        powers = np.ones((*z.shape, degree + 1))
        for d in range(1, degree + 1):
            powers[..., d] = powers[..., d - 1] * z
        columns = np.arange(self.n_vars)
        monomials = np.prod(powers[..., columns, self.exponents], axis=-1)  # (..., m)
        value = monomials @ self.coefficients
        return float(value) if np.ndim(value) == 0 else value

    def gradient(self, z: np.ndarray, first: int | None = None) -> np.ndarray:
        """The gradient dp/dz at ``z`` of shape (..., n_vars); returns shape (..., n_vars), or
        (..., first) with only the derivatives in the ``first`` variables."""
        z = np.asarray(z, dtype=float)
        return np.stack([np.asarray(d(z)) for d in self.derivatives()[:first]], axis=-1)

    def derivatives(self) -> list[SparsePolynomial]:
        """dp/dz_j for j = 0..n_vars-1, built once per polynomial and then reused (the
        verifier and the controller ask for the gradient thousands of times)."""
        if not self._derivatives:
            for j in range(self.n_vars):
                active = self.exponents[:, j] > 0
                reduced = self.exponents[active].copy()
                scale = reduced[:, j].astype(float)
                reduced[:, j] -= 1
                self._derivatives.append(
                    SparsePolynomial(reduced, self.coefficients[active] * scale)
                )
        return self._derivatives

    def to_json(self) -> list[list]:
        """The certificate-file form: ``[[exponents...], coefficient]`` per term."""
        return [
            [[int(e) for e in row], float(c)]
            for row, c in zip(self.exponents, self.coefficients, strict=True)
        ]

    @staticmethod
    def from_json(terms: list, n_vars: int) -> SparsePolynomial:
        """Inverse of :meth:`to_json`; raises ValueError with the term index on bad data."""
        if not isinstance(terms, list):
            raise ValueError("expected a list of [exponents, coefficient] terms")
        exponents = np.zeros((len(terms), n_vars), dtype=np.int64)
        coefficients = np.zeros(len(terms))
        for i, term in enumerate(terms):
            if not (isinstance(term, list) and len(term) == 2 and isinstance(term[0], list)):
                raise ValueError(f"term {i}: expected [exponents, coefficient]")
            powers, coefficient = term
            if len(powers) != n_vars:
                raise ValueError(f"term {i}: expected {n_vars} exponents, got {len(powers)}")
            if not all(isinstance(e, int) and not isinstance(e, bool) and e >= 0 for e in powers):
                raise ValueError(f"term {i}: exponents must be non-negative integers")
            if sum(powers) > MAX_DEGREE:
                raise ValueError(f"term {i}: degree {sum(powers)} above {MAX_DEGREE}")
            if isinstance(coefficient, bool) or not isinstance(coefficient, int | float):
                raise ValueError(f"term {i}: coefficient must be a number")
            if not np.isfinite(coefficient):
                raise ValueError(f"term {i}: coefficient is not finite")
            exponents[i] = powers
            coefficients[i] = coefficient
        return SparsePolynomial(exponents, coefficients)

    @staticmethod
    def from_drake(polynomial, variables) -> SparsePolynomial:
        """From a ``pydrake.symbolic.Polynomial`` in (a subset of) ``variables``.

        Args:
            polynomial: pydrake.symbolic.Polynomial with constant coefficients.
            variables: sequence of pydrake.symbolic.Variable fixing the column order.
        """
        variables = list(variables)
        index = {v.get_id(): j for j, v in enumerate(variables)}
        terms = polynomial.monomial_to_coefficient_map()
        exponents = np.zeros((len(terms), len(variables)), dtype=np.int64)
        coefficients = np.zeros(len(terms))
        for i, (monomial, coefficient) in enumerate(terms.items()):
            for variable, power in monomial.get_powers().items():
                if variable.get_id() not in index:
                    raise ValueError(f"variable {variable} is not one of {variables}")
                exponents[i, index[variable.get_id()]] = power
            coefficients[i] = coefficient.Evaluate()
        return SparsePolynomial(exponents, coefficients)

    def to_drake(self, variables):
        """The ``pydrake.symbolic.Polynomial`` in ``variables`` (pydrake Variables, in order)."""
        from pydrake.symbolic import Monomial, Polynomial

        variables = list(variables)
        terms = {}
        for row, coefficient in zip(self.exponents, self.coefficients, strict=True):
            monomial = Monomial({v: int(e) for v, e in zip(variables, row, strict=True) if e})
            terms[monomial] = terms.get(monomial, 0.0) + float(coefficient)
        return Polynomial(terms)


@dataclass(frozen=True)
class MaxOfPolynomials:
    """V(z) = max_k parts[k](z): its sublevel set {V <= eta} is the intersection of the parts'.

    The certificate file stores it as ``{"max": [part, part, ...]}`` (each part in the
    form of :meth:`SparsePolynomial.to_json`).

    Attributes:
        parts: the polynomials, all in the same variables.
    """

    parts: tuple[SparsePolynomial, ...]

    def __post_init__(self) -> None:
        if not self.parts:
            raise ValueError("a max needs at least one polynomial")
        if len({p.n_vars for p in self.parts}) != 1:
            raise ValueError("all parts must have the same variables")

    @property
    def n_vars(self) -> int:
        """Number of variables."""
        return self.parts[0].n_vars

    @property
    def degree(self) -> int:
        """The largest degree of the parts."""
        return max(p.degree for p in self.parts)

    def __call__(self, z: np.ndarray) -> np.ndarray | float:
        """max over the parts at ``z`` (..., n_vars): shape (...), a float for one point."""
        value = np.max(np.stack([np.asarray(p(z)) for p in self.parts]), axis=0)
        return float(value) if np.ndim(value) == 0 else value

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """The gradient of the largest part at each point (where several parts tie, the
        first of them): shape (..., n_vars)."""
        z = np.asarray(z, dtype=float)
        values = np.stack([np.asarray(p(z)) for p in self.parts])  # (k, ...)
        largest = np.argmax(values, axis=0)
        gradients = np.stack([p.gradient(z) for p in self.parts])  # (k, ..., n_vars)
        return np.take_along_axis(gradients, largest[None, ..., None], axis=0)[0]

    def to_json(self) -> dict[str, list]:
        """``{"max": [terms, terms, ...]}``."""
        return {"max": [p.to_json() for p in self.parts]}

    @staticmethod
    def from_json(data: dict, n_vars: int) -> MaxOfPolynomials:
        """Inverse of :meth:`to_json`; raises ValueError naming the part on bad data."""
        if set(data) != {"max"} or not isinstance(data["max"], list) or not data["max"]:
            raise ValueError('expected {"max": [polynomial, ...]} with at least one polynomial')
        parts = []
        for k, terms in enumerate(data["max"]):
            try:
                parts.append(SparsePolynomial.from_json(terms, n_vars))
            except ValueError as error:
                raise ValueError(f"max[{k}]: {error}") from None
        return MaxOfPolynomials(tuple(parts))


def polynomial_parts(V: SparsePolynomial | MaxOfPolynomials) -> tuple[SparsePolynomial, ...]:
    """The polynomials whose maximum is V (V itself for a single polynomial)."""
    return V.parts if isinstance(V, MaxOfPolynomials) else (V,)


def lyapunov_from_json(data, n_vars: int) -> SparsePolynomial | MaxOfPolynomials:
    """A certificate's ``V``: a term list, or ``{"max": [...]}``."""
    if isinstance(data, dict):
        return MaxOfPolynomials.from_json(data, n_vars)
    return SparsePolynomial.from_json(data, n_vars)
