"""``rise-arm inspect``: what rise_arm makes of a robot model."""

import json

import numpy as np

from ._options import add_robot_arguments, config_from_args


def _inspect(args) -> int:
    from ..experiment.scenario import Scenario

    args.config = None
    scenario = Scenario.from_config(config_from_args(args))
    robot, regressor = scenario.robot, scenario.regressor
    residual = regressor.identity_residual()
    conditions = scenario.conditions()
    g = scenario.gains.for_joints(robot.nv)
    joints = []
    for i, name in enumerate(robot.joint_names):
        joints.append(
            {
                "name": name,
                "bounded": bool(robot.bounded[i]),
                "lower": _finite(robot.lower_limit[i]),
                "upper": _finite(robot.upper_limit[i]),
                "velocity_limit": _finite(robot.velocity_limit[i]),
                "effort_limit": _finite(robot.effort_limit[i]),
                "damping": float(robot.model.damping[i]),
                "friction": float(robot.model.friction[i]),
                "armature": float(robot.model.armature[i]),
                "k_s": float(g.k_s[i]),
                "beta": float(g.beta[i]),
                "alpha_1": float(g.alpha_1[i]),
                "alpha_2": float(g.alpha_2[i]),
                "joint_scale": float(scenario.joint_scale[i]),
                "condition_24": bool(conditions.alpha_1_ok[i] and conditions.alpha_2_ok[i]),
                "applied_beta": float(conditions.beta[i]),
                "beta_bound": float(conditions.beta_bound[i]),
                "condition_25": bool(conditions.beta_ok[i]),
            }
        )
    info = {
        "robot": robot.name,
        "source": robot.source,
        "nq": robot.nq,
        "nv": robot.nv,
        "locked_joints": list(robot.locked_joints),
        "notices": list(robot.notices),
        "n_full_params": regressor.n_full,
        "n_base_params": regressor.n_base,
        "identity_residual": residual,
        "joints": joints,
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    lines = [
        f"robot {robot.name} (from {robot.source}): nq {robot.nq}, nv {robot.nv}",
        f"locked joints: {', '.join(robot.locked_joints) or 'none'}",
        *[f"note: {n}" for n in robot.notices],
        f"parameters: {regressor.n_full} full (10 per body, armature, 3 friction per joint), {regressor.n_base} base",
        f"identity |Y_b θ_b - (rnea + f)| / |rnea + f|: {residual:.2e} (20 random states)",
        "",
        f"{'joint':24s}{'range [rad]':>18s}{'v max':>8s}{'τ max':>8s}{'damp':>7s}{'fric':>7s}{'armat':>8s}",
    ]
    for j in joints:
        span = "continuous" if j["lower"] is None else f"[{j['lower']:.2f}, {j['upper']:.2f}]"
        lines.append(
            f"{j['name'][:23]:24s}{span:>18s}{_show(j['velocity_limit']):>8s}{_show(j['effort_limit']):>8s}"
            f"{j['damping']:7.3g}{j['friction']:7.3g}{j['armature']:8.3g}"
        )
    lines += [
        "",
        f"default gains (bandwidth {scenario.config['controller']['bandwidth']:g} rad/s): "
        f"k_s {g.k_s[0]:g}, β {g.beta[0]:g}, α1 {g.alpha_1[0]:g}, α2 {g.alpha_2[0]:g}, "
        "μ scaled per joint by D",
        "conditions: (24) α1 > 1/2, α2 > 1; (25) D β > ζ_Nd + ζ_Nd2/α2, with N_d of eq. (19) from the "
        "default simulated truth",
        f"{'joint':24s}{'D [kg·m²]':>11s}{'(24)':>7s}{'D β':>10s}{'bound':>10s}{'(25)':>7s}",
    ]
    for j in joints:
        lines.append(
            f"{j['name'][:23]:24s}{j['joint_scale']:11.4g}{'holds' if j['condition_24'] else 'fails':>7s}"
            f"{j['applied_beta']:10.4g}{j['beta_bound']:10.4g}{'holds' if j['condition_25'] else 'fails':>7s}"
        )
    print("\n".join(lines))
    return 0


def _finite(x: float):
    return float(x) if np.isfinite(x) else None


def _show(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    inspect = commands.add_parser(
        "inspect",
        help="what rise_arm makes of a robot model",
        description="Joints, limits, parameter counts, the regressor identity, default gains and "
        "the conditions (24)-(25). Run it first on your own URDF.",
    )
    add_robot_arguments(inspect)
    inspect.add_argument("--json", action="store_true", help="print one JSON object")
    inspect.set_defaults(run=_inspect)
