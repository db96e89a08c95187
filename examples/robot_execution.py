"""
A grating demonstration on a simulated arm
==========================================

Run a grating demonstration on a simulated KUKA iiwa, with an obstacle on its reach, and plan around it.

Run: ``SEGPROMP_DATA=../shared/data .venv/bin/python examples/robot_execution.py`` (needs
``segpromp[sim]``); writes ``results/examples/execution.gif``.
"""

import numpy as np

import segpromp as sp
from segpromp.datasets.real import load_grating
from segpromp.robot import SimulatedArm, plan_around

data = load_grating()
demo = data.demos[0]
reach = data.labels[0] == 1
center = demo[reach][np.count_nonzero(reach) // 2, :3]  # a sphere right on the reach path

with SimulatedArm("kuka_iiwa") as arm:
    arm.add_obstacle(center, radius=0.05)
    as_recorded = arm.execute(demo)  # kinematic controller: IK every step, every link checked
    print("as recorded:", as_recorded.ok, as_recorded.reasons)
    try:
        planned = plan_around(arm, demo, margin=0.02)  # end effector around the sphere, links kept clear
        print("planned:", planned.summary())
        print("wrote", planned.render("results/examples/execution.gif", every=60))
    except sp.InfeasibleError as exc:
        print("cannot clear the arm:", exc)
