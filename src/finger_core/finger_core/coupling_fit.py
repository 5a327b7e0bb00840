"""The Eq. 17 coupling as a quartic: its minimax fit (a linear programme) and the optimality
certificate that checks a stored fit without solving the LP.

MuJoCo's joint equality couples θ4 to θ3 through a polynomial (``polycoef``, degree 4). The
polynomial is the minimax (Chebyshev) fit of ``finger_core.coupling.theta4_from_theta3`` on
``COUPLING_FIT_SAMPLES`` points of ``COUPLING_FIT_RANGE``:

* ``coupling_polycoef`` solves the LP (scipy HiGHS, imported inside that function only: the
  nodes import this module and must not pay for ``scipy.optimize``, ~47 MB of RSS);
* ``coupling_fit_yaml`` writes the stored fit file (the simulator's is
  ``hand_sim_node/models/dip_coupling_fit.yaml``);
* ``check_coupling_fit`` refuses a polycoef that is not the stored fit, or a stored fit that
  is not the minimax fit of the Eq. 17 code in use (``coupling_fit_error``: de la Vallée
  Poussin's lower bound), with no LP.

ROS-free and MuJoCo-free: arrays and floats in, ``ConfigError`` out.
"""
from __future__ import annotations

import functools

import numpy as np

from .config import load_yaml
from .coupling import theta4_from_theta3
from .errors import ConfigError
from .geometry import CouplingParams

#: θ3 range (rad) over which the Eq. 17 quartic of the DIP coupling is fitted.
COUPLING_FIT_RANGE = (-1.6, 0.0)
#: Samples of that range the fit is a minimax fit on.
COUPLING_FIT_SAMPLES = 3201
#: A polycoef may differ from the stored fit by this much per coefficient (as the MJCF's
#: 12 significant digits do).
COUPLING_COEF_TOL = 1e-9
#: The stored fit's worst error may exceed the best error any quartic can reach on the
#: samples (its alternation lower bound) by this much (rad); HiGHS's feasibility tolerance.
COUPLING_OPTIMALITY_TOL = 1e-7
#: The CouplingParams fields a stored fit records (a fit is only valid for these values).
COUPLING_FIELDS = ('rho', 'rp', 'Lg', 'rt', 'L3', 'branch')
#: Configuration key the refusals name (the MJCF equality of the coupling).
COUPLING_KEY = 'model.dip_coupling'


def _samples(lo: float, hi: float, samples: int, params: CouplingParams):
    """(x, y): ``samples`` θ3 values (rad) of [lo, hi] and Eq. 17's θ4 (rad) at each."""
    x = np.linspace(lo, hi, samples)
    return x, np.array([theta4_from_theta3(t, params) for t in x])


@functools.lru_cache(maxsize=8)
def coupling_polycoef(lo: float = COUPLING_FIT_RANGE[0], hi: float = COUPLING_FIT_RANGE[1],
                      samples: int = COUPLING_FIT_SAMPLES,
                      params: CouplingParams = CouplingParams()) -> tuple[tuple[float, ...], float]:
    """Eq. 17 as a minimax (Chebyshev) quartic θ4 ≈ Σ c_i θ3^i over θ3 in [lo, hi] rad.

    Uses ``finger_core.coupling.theta4_from_theta3`` (branch ``params.branch``) on ``samples``
    points and a linear programme minimising the largest error. Returns
    ``(coeffs, max_error)``: 5 coefficients lowest order first (MuJoCo ``polycoef``) and the
    maximum absolute fit error (rad) over the samples. A least-squares fit
    (``finger_core.coupling.fit_polynomial``) has 7.1e-4 rad over [-1.6, 0]; this one 3.0e-4.

    The simulator does not call this (``import scipy.optimize`` is ~47 MB of RSS and the LP
    ~0.3 s): it checks the model against the stored result (``check_coupling_fit``).
    """
    from scipy.optimize import linprog  # here only: no node may import scipy
    x, y = _samples(lo, hi, samples, params)
    v = np.vander(x, 5, increasing=True)
    ones = np.ones((samples, 1))
    a_ub = np.block([[v, -ones], [-v, -ones]])
    b_ub = np.concatenate([y, -y])
    res = linprog(np.r_[np.zeros(5), 1.0], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * 6,
                  method='highs')
    if not res.success:  # pragma: no cover - HiGHS solves this small LP
        raise RuntimeError(f'coupling fit failed: {res.message}')
    c = res.x[:5]
    err = float(np.max(np.abs(np.polynomial.polynomial.polyval(x, c) - y)))
    return tuple(float(ci) for ci in c), err


def coupling_fit_yaml(params: CouplingParams = CouplingParams()) -> str:
    """Text of a stored fit file (``hand_sim_node/models/dip_coupling_fit.yaml``) for
    ``params``, from the LP (needs scipy).

    After a change of ``finger_core.geometry.CouplingParams`` (or of Eq. 17's code), write
    this to the fit file and put its polycoef into finger.xml (``dip_coupling``) and its
    constant term into the ``home`` keyframe's θ4.
    """
    lo, hi = COUPLING_FIT_RANGE
    c, err = coupling_polycoef(lo, hi, COUPLING_FIT_SAMPLES, params)
    p = ', '.join(f'{f}: {getattr(params, f)!r}' for f in COUPLING_FIELDS)
    return ('# Eq. 17 minimax quartic of the DIP coupling, theta4 = sum_i polycoef[i] theta3^i, written by\n'
            '# finger_core.coupling_fit.coupling_fit_yaml() (a linear programme, scipy HiGHS). The simulator\n'
            "# checks finger.xml's dip_coupling polycoef against it at start-up (no LP, no scipy);\n"
            '# test_model.py re-derives it. Regenerate after any change of the coupling geometry.\n'
            f'coupling: {{{p}}}   # finger_core.geometry.CouplingParams\n'
            f'range: [{lo!r}, {hi!r}]   # theta3 (rad)\n'
            f'samples: {COUPLING_FIT_SAMPLES}\n'
            f'polycoef: [{", ".join(repr(x) for x in c)}]\n'
            f'max_error: {err!r}   # rad over the samples\n')


@functools.lru_cache(maxsize=4)
def stored_coupling_fit(path: str) -> dict:
    """The stored Eq. 17 fit at ``path`` as a dict, validated in shape (ConfigError if not).

    Keys: ``coupling`` (dict of the CouplingParams fields it was derived for), ``range``
    (lo, hi) rad, ``samples``, ``polycoef`` (5 floats, lowest order first), ``max_error`` rad.
    """
    d = load_yaml(path)
    try:
        rec = {'coupling': {f: d['coupling'][f] for f in COUPLING_FIELDS},
               'range': tuple(float(x) for x in d['range']), 'samples': int(d['samples']),
               'polycoef': tuple(float(x) for x in d['polycoef']), 'max_error': float(d['max_error'])}
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(COUPLING_KEY, f'malformed stored fit ({exc!r})', path) from None
    if len(rec['range']) != 2 or len(rec['polycoef']) != 5:
        raise ConfigError(COUPLING_KEY, 'malformed stored fit (range: 2, polycoef: 5 numbers)', path)
    return rec


def alternation_bound(err: np.ndarray, points: int = 6) -> float:
    """Largest m such that ``err`` has ``points`` entries, in order, of alternating sign and
    |err| >= m (0.0 if it has none)."""
    runs = []   # [sign, largest |err|] of each maximal run of one sign
    for e in err.tolist():
        sg = (e > 0.0) - (e < 0.0)
        if sg == 0:
            continue
        if runs and runs[-1][0] == sg:
            if abs(e) > runs[-1][1]:
                runs[-1][1] = abs(e)
        else:
            runs.append([sg, abs(e)])
    for m in sorted({r[1] for r in runs}, reverse=True):
        count, last = 0, 0
        for sg, a in runs:
            if a >= m and sg != last:
                count, last = count + 1, sg
        if count >= points:
            return m
    return 0.0


@functools.lru_cache(maxsize=8)
def coupling_fit_error(coeffs: tuple, params: CouplingParams = CouplingParams(),
                       lo: float = COUPLING_FIT_RANGE[0], hi: float = COUPLING_FIT_RANGE[1],
                       samples: int = COUPLING_FIT_SAMPLES) -> tuple[float, float]:
    """(worst error, lower bound of the minimax error) of the quartic ``coeffs`` against
    Eq. 17 (``finger_core.coupling.theta4_from_theta3``) on the fit's samples, rad.

    The lower bound is de la Vallée Poussin's: if the error of a polynomial of degree 4
    takes alternating signs at 6 ordered samples, no polynomial of degree 4 has a smaller
    worst error on the samples than the smallest of those 6 magnitudes (Chebyshev's
    alternation theorem on a finite set). worst - bound >= 0 is then how far ``coeffs`` can
    be from the minimax fit in worst error: a certificate without solving the LP.
    """
    x, y = _samples(lo, hi, samples, params)
    err = np.polynomial.polynomial.polyval(x, np.asarray(coeffs, dtype=float)) - y
    return float(np.max(np.abs(err))), alternation_bound(err)


def check_coupling_fit(polycoef, source: str, fit_file: str,
                       params: CouplingParams = CouplingParams()) -> tuple[float, ...]:
    """Refuse (ConfigError ``model.dip_coupling``, naming ``source``) a DIP polycoef (5,) that
    is not the Eq. 17 fit stored in ``fit_file``.

    Three checks, none of which needs scipy or an LP: (1) the stored fit was derived for
    ``params`` (the finger_core geometry in use: a changed coupling geometry with a stale
    stored fit fails here, naming the ``coupling.<field>``); (2) ``polycoef`` equals the
    stored coefficients to COUPLING_COEF_TOL; (3) the stored coefficients are, for the
    Eq. 17 code in use, the minimax fit: their worst error on the samples is the stored
    max_error and within COUPLING_OPTIMALITY_TOL of the alternation lower bound
    (``coupling_fit_error``). Returns the stored coefficients.
    """
    fit = stored_coupling_fit(fit_file)
    stale = [f for f in COUPLING_FIELDS if fit['coupling'][f] != getattr(params, f)]
    if stale:
        f = stale[0]
        raise ConfigError(COUPLING_KEY, f'the stored Eq. 17 fit {fit_file} was derived for coupling.{f} = '
                          f'{fit["coupling"][f]!r}, but finger_core.geometry.CouplingParams has '
                          f'coupling.{f} = {getattr(params, f)!r}: regenerate it '
                          '(finger_core.coupling_fit.coupling_fit_yaml) and the polycoef of finger.xml',
                          source)
    if fit['range'] != COUPLING_FIT_RANGE or fit['samples'] != COUPLING_FIT_SAMPLES:
        raise ConfigError(COUPLING_KEY, f'the stored Eq. 17 fit {fit_file} is over {fit["range"]} with '
                          f'{fit["samples"]} samples, expected {COUPLING_FIT_RANGE} with '
                          f'{COUPLING_FIT_SAMPLES}', source)
    c = fit['polycoef']
    got = np.asarray(polycoef, dtype=float)
    if got.shape != (5,) or np.abs(got - c).max() > COUPLING_COEF_TOL:
        raise ConfigError(COUPLING_KEY, f'polycoef must be the Eq. 17 fit {list(c)} ({fit_file}), '
                          f'got {got.tolist()}', source)
    worst, bound = coupling_fit_error(c, params, *COUPLING_FIT_RANGE, COUPLING_FIT_SAMPLES)
    if abs(worst - fit['max_error']) > 1e-12 or worst - bound > COUPLING_OPTIMALITY_TOL:
        raise ConfigError(COUPLING_KEY, f'the stored fit {fit_file} is not the minimax fit of Eq. 17 as '
                          f'finger_core computes it: worst error {worst:.6g} rad (stored '
                          f'{fit["max_error"]:.6g}), best possible >= {bound:.6g} rad; regenerate it '
                          '(finger_core.coupling_fit.coupling_fit_yaml)', source)
    return c
