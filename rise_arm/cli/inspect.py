"""``rise-arm inspect``: what rise_arm makes of a robot model."""

import json

from ._options import config_from_args
from .track import add_scenario_arguments


def _inspect(args) -> int:
    import numpy as np

    from .. import native
    from ..control.gains import BETA_RATIO, MATRIX_BELOW, NOISE_SHARE, PERIOD_RATE, SLOW_MODE_BELOW
    from ..experiment.scenario import Scenario
    from ..experiment.truth import (
        AMPLITUDE_MAX,
        DISTINCT_FREQUENCIES,
        ROOM_SHARE,
        SPEED_SHARE,
        TORQUE_SHARE,
        peak_nominal_torque,
        peak_speed,
    )
    from ..model.limits import DEFAULT_VELOCITY_LIMIT, EFFORT_ACCELERATION, EFFORT_FACTOR, EFFORT_REACH
    from ..model.posture import gravity_load
    from ..model.trajectory import SoftStartSinusoid

    scenario = Scenario.from_config(config_from_args(args))
    robot, regressor = scenario.robot, scenario.regressor
    residual = regressor.identity_residual()
    conditions = scenario.conditions()
    g = scenario.gains.for_joints(robot.nv)
    bandwidths = scenario.bandwidths
    matrix = np.ndim(scenario.joint_scale) == 2
    rule = scenario.config["controller"]["joint_scale"]
    units = robot.units
    defaulted = {kind: set(names) for kind, names in robot.defaulted.items()}
    load = gravity_load(robot.model, robot.q_home, robot.effort_limit)
    trajectory = scenario.trajectory
    sinusoid = isinstance(trajectory, SoftStartSinusoid)
    speed = peak_speed(trajectory, scenario.duration)
    torque_share = peak_nominal_torque(robot, trajectory, scenario.duration) / robot.effort_limit
    joints = []
    for i, name in enumerate(robot.joint_names):
        joints.append(
            {
                "name": name,
                "type": "prismatic" if robot.prismatic[i] else "revolute",
                "units": {kind: units[kind][i] for kind in units},
                "bounded": bool(robot.bounded[i]),
                "lower": _finite(robot.lower_limit[i]),
                "upper": _finite(robot.upper_limit[i]),
                "velocity_limit": _finite(robot.velocity_limit[i]),
                "velocity_limit_default": name in defaulted.get("velocity", ()),
                "effort_limit": _finite(robot.effort_limit[i]),
                "effort_limit_default": name in defaulted.get("effort", ()),
                "home": float(robot.joint_angles(robot.q_home)[i]),
                "home_gravity_load": float(load[i]),
                "damping": float(robot.model.damping[i]),
                "friction": float(robot.model.friction[i]),
                "armature": float(robot.model.armature[i]),
                "bandwidth": float(bandwidths.omega[i]),
                "bandwidth_cap": bandwidths.reason[i] or None,
                "k_s": float(g.k_s[i]),
                "beta": float(g.beta[i]),
                "alpha_1": float(g.alpha_1[i]),
                "alpha_2": float(g.alpha_2[i]),
                "joint_scale": float(np.diag(scenario.joint_scale)[i] if matrix else scenario.joint_scale[i]),
                "condition_24": bool(conditions.alpha_1_ok[i] and conditions.alpha_2_ok[i]),
                "applied_beta": float(conditions.beta[i]),
                "torque_rate": float(scenario.torque_rate[i]),
                "beta_bound": float(conditions.beta_bound[i]),
                "condition_25": bool(conditions.beta_ok[i]),
                "amplitude": float(trajectory.amplitude[i]) if sinusoid else None,
                "omega": float(trajectory.omega[i]) if sinusoid else None,
                "peak_speed": float(speed[i]),
                "peak_nominal_torque_share": float(torque_share[i]),
            }
        )
    payload = _payload(scenario)
    for j, row in zip(joints, payload["joints"] if payload else ()):
        j |= row
    loop, loop_reason, plant = _loop(scenario)
    plant_notices = tuple(getattr(plant, "notices", ()))  # MuJoCo's balanced inertias
    integrator, substeps = getattr(plant, "integrator", ""), getattr(plant, "substeps", None)  # plant.integrator
    info = {
        "robot": robot.name,
        "source": robot.source,
        "nq": robot.nq,
        "nv": robot.nv,
        "locked_joints": list(robot.locked_joints),
        "notices": list(robot.notices),
        "plant_notices": list(plant_notices),
        "q_home": robot.q_home.tolist(),
        "n_full_params": regressor.n_full,
        "n_base_params": regressor.n_base,
        "identity_residual": residual,
        "bandwidth_requested": bandwidths.requested,
        "fastest_mode": bandwidths.fastest_mode,
        "fastest_mode_limit": bandwidths.period_limit,
        "joint_scale_rule": "matrix" if matrix else "per-joint",
        "joint_scale_setting": rule if isinstance(rule, str) else "numbers",
        "joint_scale_reason": scenario.joint_scale_reason,
        "trajectory": type(trajectory).__name__,
        "duration": scenario.duration,
        "loop": loop,
        "loop_reason": loop_reason,
        "integrator": integrator,
        "substeps": substeps,
        "native": native.status(),
        "payload": payload and payload["payloads"],
        "joints": joints,
    }
    if args.json:
        from ..experiment.resolved import resolved_config

        info["resolved"] = resolved_config(scenario)
        print(json.dumps(info, indent=2))
        return 0
    lines = [
        f"robot {robot.name} (from {robot.source}): nq {robot.nq}, nv {robot.nv}",
        f"locked joints: {', '.join(robot.locked_joints) or 'none'}",
        *[f"note: {n}" for n in (*robot.notices, *plant_notices)],
        f"parameters: {regressor.n_full} full (10 per body, armature, 3 friction per joint), {regressor.n_base} base",
        f"identity |Y_b θ_b - (rnea + f)| / |rnea + f|: {residual:.2e} (20 random states)",
        f"simulation loop of {scenario.default_controller}: {loop}"
        + (f" ({loop_reason})" if loop_reason else " (one compiled call a block of steps)"),
        f"integration: {integrator or plant.engine + ' Runge-Kutta'} x{substeps} a period (plant.integrator = "
        f"{scenario.config['plant']['integrator']!r})",
        "Pinocchio called natively (the installed extension)"
        if native.status() == "built"
        else f"Pinocchio called from Python: {native.status()}",
        f"home posture q_home = [{', '.join(f'{x:.4g}' for x in robot.q_home)}]: gravity takes at most "
        f"{np.max(load):.0%} of an effort limit there ({robot.joint_names[int(np.argmax(load))]})",
        "",
        "limits (* a default: the model gives none; effort "
        f"{EFFORT_FACTOR:g} × (max(|G_i| + M_ii · {EFFORT_ACCELERATION:g}) within {EFFORT_REACH:g} of home "
        "+ friction + damping · v max), "
        f"velocity {DEFAULT_VELOCITY_LIMIT['revolute']:g} rad/s or {DEFAULT_VELOCITY_LIMIT['prismatic']:g} m/s)",
        f"{'joint':24s}{'unit':>5s}{'range':>17s}{'home':>8s}{'v max':>9s}{'τ max':>10s}{'G/τmax':>7s}"
        f"{'damp':>7s}{'fric':>7s}{'armat':>8s}",
    ]
    for j in joints:
        span = "continuous" if j["lower"] is None else f"[{j['lower']:.2f}, {j['upper']:.2f}]"
        v_max = _show(j["velocity_limit"]) + ("*" if j["velocity_limit_default"] else "")
        t_max = _show(j["effort_limit"]) + ("*" if j["effort_limit_default"] else "")
        lines.append(
            f"{j['name'][:23]:24s}{j['units']['position']:>5s}{span:>17s}{j['home']:8.3g}{v_max:>9s}{t_max:>10s}"
            f"{j['home_gravity_load']:7.0%}{j['damping']:7.3g}{j['friction']:7.3g}{j['armature']:8.3g}"
        )
    lines += [
        "",
        f"trajectory: {type(trajectory).__name__} over {scenario.duration:g} s"
        + (
            f"; by default eq. (28) per joint around home, A = min({ROOM_SHARE:g} × the room to the nearer "
            f"limit, {AMPLITUDE_MAX:g}, {SPEED_SHARE:g} v max / ω), ω = 1 + 0.15 (i mod {DISTINCT_FREQUENCIES}) "
            "rad/s, then A lowered until the nominal torque (the URDF's friction and damping included) stays "
            f"within {TORQUE_SHARE:.0%} of the effort limit"
            if sinusoid
            else _waypoints_line(trajectory)
        ),
        f"{'joint':24s}{'A':>12s}{'ω [rad/s]':>11s}{'peak v':>13s}{'peak τ/τmax':>13s}",
    ]
    for j in joints:
        units = j["units"]
        amplitude = "-" if j["amplitude"] is None else f"{j['amplitude']:.3g} {units['position']}"
        omega = "-" if j["omega"] is None else f"{j['omega']:.3g}"
        speed = f"{j['peak_speed']:.3g} {units['velocity']}"
        lines.append(
            f"{j['name'][:23]:24s}{amplitude:>12s}{omega:>11s}{speed:>13s}{j['peak_nominal_torque_share']:13.0%}"
        )
    lines += [
        "",
        f"default gains: bandwidth ω {bandwidths.requested:g} rad/s asked, capped per joint; k_s = ω - 1, "
        f"β = {BETA_RATIO:g} ω (* raised until D β reaches the largest rate of the nominal torque, rigid body "
        f"and URDF friction, along the desired motion, with a step D β dt within {NOISE_SHARE:.0%} of the effort "
        "limit), α1 = ω / 3.75 (on a damped joint whose ω a cap lowered, K / (m + b / ω asked) for ω), "
        "α2 = 0.75 α1, "
        + (
            f"μ scaled by the full D = M(q_home) + B/ω, sgn(e_2) joint by joint (controller.joint_scale = '{rule}'"
            + (f": {scenario.joint_scale_reason}" if scenario.joint_scale_reason else "")
            + "; D's diagonal below)"
            if matrix
            else "μ scaled per joint by D"
            + (
                f" (controller.joint_scale = 'auto': {scenario.joint_scale_reason})"
                if scenario.joint_scale_reason
                else ""
            )
        ),
        f"caps: encoder noise K σ_v within {NOISE_SHARE:.0%} of the effort limit; fastest mode of M⁻¹K "
        f"{bandwidths.fastest_mode:.4g} rad/s, limit {bandwidths.period_limit:.4g} rad/s ({PERIOD_RATE:g} / dt)",
        *(
            [
                "coupled chain: the per-joint rule lowers the joints marked 'control period'; "
                "controller.joint_scale = 'matrix' scales μ by the full D = M(q_home) + B/ω instead, whose modes "
                f"start at ω ('auto', the default, takes it where a joint is lowered below {MATRIX_BELOW:.2g} of ω, "
                f"or a mode of M⁻¹K is below {SLOW_MODE_BELOW:.2g} of its joints' α1; README: corpus)"
            ]
            if "control period" in bandwidths.reason and not matrix
            else []
        ),
        "conditions: (24) α1 > 1/2, α2 > 1; (25) D β > ζ_Nd + ζ_Nd2/α2, with N_d of eq. (19) from the "
        "default simulated truth",
        f"{'joint':24s}{'ω [rad/s]':>10s}{'capped by':>16s}{'D':>11s}{'(24)':>7s}{'D β':>10s} {'bound':>10s}"
        f"{'(25)':>7s}",
    ]
    for j in joints:
        lines.append(
            f"{j['name'][:23]:24s}{j['bandwidth']:10.4g}{j['bandwidth_cap'] or '-':>16s}{j['joint_scale']:11.4g}"
            f"{'holds' if j['condition_24'] else 'fails':>7s}"
            f"{j['applied_beta']:10.4g}{'*' if j['beta'] > BETA_RATIO * j['bandwidth'] * (1 + 1e-12) else ' '}"
            f"{j['beta_bound']:10.4g}{'holds' if j['condition_25'] else 'fails':>7s}"
        )
    if payload:
        lines += ["", *_payload_lines(payload, joints)]
    print("\n".join(lines))
    return 0


def _payload(scenario) -> dict | None:
    """The payloads and their effect on the nominal torque along the trajectory; None without a payload."""
    if not scenario.payload:
        return None
    from ..experiment.payload_effort import payload_effort

    effort = payload_effort(scenario.robot, scenario.trajectory, scenario.duration, scenario.payload)
    without, carrying = effort.peaks()
    limit = scenario.robot.effort_limit
    return {
        "payloads": [p.table() | {"release": _finite(p.release)} for p in scenario.payload],
        "described": [p.describe() for p in scenario.payload],
        "joints": [
            {
                "peak_nominal_torque": float(a),
                "peak_nominal_torque_payload": float(b),
                "payload_over_limit": bool(b > m),
            }
            for a, b, m in zip(without, carrying, limit)
        ],
    }


def _payload_lines(payload: dict, joints: list) -> list[str]:
    """The payload section of the table: its entries, then the peak nominal torque per joint with and without."""
    lines = [
        "payload (the controller is not told): " + "; ".join(payload["described"]),
        "peak nominal torque |rnea(q_d, q̇_d, q̈_d)| along the trajectory (gravity and inertia, no friction), "
        "with the payload carried when attached",
        f"{'joint':24s}{'without':>12s}{'with':>12s}{'change':>10s}{'τ max':>10s}",
    ]
    for j in joints:
        a, b = j["peak_nominal_torque"], j["peak_nominal_torque_payload"]
        change = f"{(b - a) / a:+.0%}" if a > 0 else "-"
        over = " beyond" if j["payload_over_limit"] else ""
        lines.append(f"{j['name'][:23]:24s}{a:12.4g}{b:12.4g}{change:>10s}{_show(j['effort_limit']):>10s}{over}")
    return lines


def _loop(scenario) -> tuple[str, str, object]:
    """The loop a run of ``scenario`` takes (:func:`~rise_arm.sim.simulate.loop_choice`), why, and its plant.

    Where ``run.loop = 'fused'`` cannot run, the general loop and the reason the run would refuse.
    """
    from ..sim.sensors import Encoder
    from ..sim.simulate import loop_choice

    setting = scenario.config["run"]["loop"]
    encoder = Encoder(scenario.robot, scenario.dt, scenario.counts_per_rev)
    args = scenario.plant(scenario.seed), scenario.controller(scenario.default_controller), scenario.trajectory
    taken, why = loop_choice(*args, dt=scenario.dt, encoder=encoder, loop="general" if setting == "general" else "auto")
    if setting == "fused" and taken != "fused":
        why = f"run.loop = 'fused' refuses: {why}"
    return taken, why, args[0]


def _waypoints_line(trajectory) -> str:
    """How a waypoint trajectory moves, in one clause; "" for another trajectory."""
    times = getattr(trajectory, "times", None)
    if times is None:
        return ""
    return (
        f"; {len(times)} waypoints (offsets from home): the arm starts at the first, holds it until "
        f"{times[0]:g} s, and rests at the last from {times[-1]:g} s (trajectory.points at trajectory.times)"
    )


def _finite(x: float):
    import numpy as np

    return float(x) if np.isfinite(x) else None


def _show(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    inspect = commands.add_parser(
        "inspect",
        help="what rise_arm makes of a robot model",
        description="Joints, units and limits (with the defaults used where the model gives none), the home "
        "posture and its gravity load, the desired trajectory per joint, parameter counts, the regressor "
        "identity, per-joint bandwidths and their caps, default gains and the conditions (24)-(25). Run it "
        "first on your own URDF. The options and --config set the scenario as track's do.",
    )
    add_scenario_arguments(inspect)
    inspect.add_argument("--json", action="store_true", help="print one JSON object")
    inspect.set_defaults(run=_inspect)
