"""Figures of merit of a run, and the paper's equal-variance t-test (Tables I and II)."""

from dataclasses import asdict, dataclass

import numpy as np

from ..sim.simulate import SimulationResult

__all__ = ["FINAL_WINDOW", "TTest", "parameter_error", "rms", "summarise", "t_test"]


def rms(x: np.ndarray, axis=0) -> np.ndarray:
    r"""Root mean square along ``axis``, :math:`\sqrt{\tfrac{1}{N}\sum_k x_k^2}`, in the unit of ``x``."""
    return np.sqrt(np.mean(np.square(x), axis=axis))


@dataclass(frozen=True)
class TTest:
    """Two-sample t-test assuming equal variances, laid out as the paper's Tables I and II.

    Attributes:
        mean_1: Mean of sample 1.
        mean_2: Mean of sample 2.
        variance_1: Sample variance of sample 1 (n - 1 in the denominator).
        variance_2: Sample variance of sample 2.
        observations_1: Size of sample 1.
        observations_2: Size of sample 2.
        pooled_variance: Pooled variance.
        df: Degrees of freedom.
        t: t statistic for mean_1 - mean_2.
        p_one_tail: p of the one-tailed test that mean_1 > mean_2.
        t_critical_one_tail: One-tailed critical t at the significance level.
        p_two_tail: p of the two-tailed test.
        t_critical_two_tail: Two-tailed critical t at the significance level.
        alpha: Significance level.
    """

    mean_1: float
    mean_2: float
    variance_1: float
    variance_2: float
    observations_1: int
    observations_2: int
    pooled_variance: float
    df: int
    t: float
    p_one_tail: float
    t_critical_one_tail: float
    p_two_tail: float
    t_critical_two_tail: float
    alpha: float = 0.05

    def as_dict(self) -> dict:
        """Plain-float dictionary, for JSON."""
        return {k: (int(v) if isinstance(v, (int, np.integer)) else float(v)) for k, v in asdict(self).items()}


def t_test(sample_1, sample_2, alpha: float = 0.05) -> TTest:
    """Equal-variance two-sample t-test of ``mean_1 > mean_2``, as in the paper's Tables I, II.

    Args:
        sample_1: Values of the first group (the paper's "Variable 1", RISE alone).
        sample_2: Values of the second group (RISE with adaptation).
        alpha: Significance level of the critical values.
    """
    import scipy.stats  # here, not at import: a run's summary needs none of it, and it takes a while to load

    a, b = np.asarray(sample_1, dtype=float), np.asarray(sample_2, dtype=float)
    n_a, n_b = a.size, b.size
    df = n_a + n_b - 2
    var_a, var_b = np.var(a, ddof=1), np.var(b, ddof=1)
    pooled = ((n_a - 1) * var_a + (n_b - 1) * var_b) / df
    two = scipy.stats.ttest_ind(a, b, equal_var=True)
    one = scipy.stats.ttest_ind(a, b, equal_var=True, alternative="greater")
    return TTest(
        mean_1=float(a.mean()),
        mean_2=float(b.mean()),
        variance_1=float(var_a),
        variance_2=float(var_b),
        observations_1=n_a,
        observations_2=n_b,
        pooled_variance=float(pooled),
        df=df,
        t=float(two.statistic),
        p_one_tail=float(one.pvalue),
        t_critical_one_tail=float(scipy.stats.t.ppf(1.0 - alpha, df)),
        p_two_tail=float(two.pvalue),
        t_critical_two_tail=float(scipy.stats.t.ppf(1.0 - alpha / 2.0, df)),
        alpha=alpha,
    )


#: Share of a run, at its end, over which the final RMS error is taken.
FINAL_WINDOW = 0.25


def summarise(result: SimulationResult) -> dict:
    """Per-joint figures of a run, as ``rise-arm track --json`` prints them.

    ``saturated_fraction`` is the share of logged samples at which the controller's torque
    (``tau_commanded``, or ``tau`` where the result has none) was beyond the joint's effort limit;
    ``max_abs_torque`` and ``effort_limit_exceeded`` are of the torque applied (``tau``).
    ``position_limit_exceeded`` is whether the true configuration left a joint's position range
    (``result.range_exit``). ``success`` is false for a divergence, an applied torque beyond a limit or a
    position beyond a range; ``message`` names the first of these that holds.
    """
    N = len(result.t)
    final = result.e_1[int((1.0 - FINAL_WINDOW) * N) :]
    first = result.e_1[: max(1, int(FINAL_WINDOW * N))]
    effort = np.full(result.tau.shape[1], np.inf) if result.effort_limit is None else result.effort_limit
    peak = np.max(np.abs(result.tau), axis=0)
    exceeded = bool(np.any(peak > effort))
    commanded = result.tau if result.tau_commanded is None else result.tau_commanded
    saturated = np.mean(np.abs(commanded) > effort, axis=0) if len(commanded) else np.zeros(len(effort))
    return {
        "robot": result.robot,
        "plant": result.plant,
        "controller": result.controller,
        "seed": result.seed,
        "nv": int(result.tau.shape[1]),
        "n_base_params": None if result.theta_hat is None else int(result.theta_hat.shape[1]),
        "joint_names": list(result.joint_names),
        "units": {k: list(v) for k, v in result.units.items()},
        "duration": float(result.t[-1]),
        "rms_error": rms(result.e_1).tolist(),
        "rms_error_first": rms(first).tolist(),
        "rms_error_final": rms(final).tolist(),
        "rms_torque": rms(result.tau).tolist(),
        "max_abs_torque": peak.tolist(),
        "effort_limit": [None if not np.isfinite(e) else float(e) for e in effort],
        "effort_limit_exceeded": exceeded,
        "saturated_fraction": saturated.tolist(),
        "position_limit_exceeded": bool(result.range_exit),
        "success": bool(result.success and not exceeded and not result.range_exit),
        "message": _verdict(result, exceeded),
    }


def _verdict(result: SimulationResult, exceeded: bool) -> str:
    """The run's ``message``: its own where it diverged, else the first limit it passed, else "completed"."""
    if not result.success:
        return result.message
    if exceeded:
        return "effort limit exceeded"
    return result.range_exit or result.message


def parameter_error(result: SimulationResult, column_kinds) -> dict[str, float | None]:
    r"""How far the run's final estimate is from the simulated truth, relative, in the estimate's basis.

    .. math::
        \frac{\lVert\hat\theta_R(T) - \theta_R\rVert}{\lVert\theta_R\rVert}

    over the rigid-body base parameters R (``parameter_error``: the base columns of Pinocchio's
    inertial parameters) and over all of them, armature and friction included
    (``parameter_error_all``).

    Args:
        result: A run; its ``theta_hat`` ``(N, p)`` and ``theta_true`` ``(p,)`` are compared.
        column_kinds: The kind of each base column ``(p,)``, as
            :meth:`rise_arm.Regressor.column_kinds` gives it: 0 inertial, 1 armature, 2 friction.

    Returns:
        ``{"parameter_error": ..., "parameter_error_all": ...}``, each None where the run has no
        estimate or no truth (a controller that does not adapt), or the truth is zero.
    """
    none = {"parameter_error": None, "parameter_error_all": None}
    if result.theta_hat is None or result.theta_true is None or not len(result.theta_hat):
        return none
    estimate, truth = np.asarray(result.theta_hat[-1], dtype=float), np.asarray(result.theta_true, dtype=float)
    rigid = np.asarray(column_kinds) == 0
    if estimate.shape != truth.shape or rigid.shape != truth.shape:
        return none

    def relative(mask) -> float | None:
        scale = float(np.linalg.norm(truth[mask]))
        return float(np.linalg.norm(estimate[mask] - truth[mask]) / scale) if scale > 0.0 else None

    return {"parameter_error": relative(rigid), "parameter_error_all": relative(np.ones_like(rigid))}
