"""Your own MuJoCo loop on the panda's URDF, with rise_arm's RISE + adaptive controller inside it.

Provenance: issue 12 (a second engine): MuJoCo's own URDF import and mj_step, one step per 1 ms.
"""

import argparse
import sys

import numpy as np

from rise_arm import MissingExtraError, Scenario
from rise_arm._optional import require

try:
    mujoco = require("mujoco", extra="mujoco")
except MissingExtraError as error:
    sys.exit(f"mujoco_own_loop.py: {error}")

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
args = parser.parse_args()

# rise_arm's side: the default panda experiment's controller, trajectory and joints.
scenario = Scenario.from_config({"robot": {"name": "panda"}, "run": {"duration": args.duration}})
robot, controller, desired, dt = scenario.robot, scenario.controller(), scenario.trajectory, scenario.dt

# Your side: MuJoCo's model of the same URDF, meshes dropped (no package:// lookups), 1 ms steps.
spec = mujoco.MjSpec.from_file(str(robot.urdf))
for element in [*spec.geoms, *spec.meshes]:
    spec.delete(element)
model = spec.compile()
model.opt.timestep = dt  # [s]
data = mujoco.MjData(model)
qpos = [model.joint(name).qposadr[0] for name in robot.joint_names]
dofs = [model.joint(name).dofadr[0] for name in robot.joint_names]

steps = int(round(args.duration / dt))
data.qpos[qpos] = robot.q_home + desired.derivatives(0.0)[0]
errors = np.empty((steps, robot.nv))
controller.reset()
for k in range(steps):
    data.qfrc_applied[dofs] = controller(k * dt, data.qpos[qpos], data.qvel[dofs])  # q [rad], v [rad/s] in; τ [N·m]
    mujoco.mj_step(model, data)
    errors[k] = robot.q_home + desired.derivatives((k + 1) * dt)[0] - data.qpos[qpos]
print("final-quarter RMS error per joint [rad]:", np.sqrt(np.mean(errors[-steps // 4 :] ** 2, axis=0)).round(7))
