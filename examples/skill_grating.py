"""
A skill from the grating demonstrations
=======================================

A skill from unlabeled demonstrations: segment the KUKA grating demos, learn the phases, run it from a new start.

Run: ``SEGPROMP_DATA=../shared/data .venv/bin/python examples/skill_grating.py``; writes
``results/examples/skill_rollout.png``, ``results/examples/skill_phases.png`` and
``results/examples/grating.skill.npz``.
"""

import numpy as np

import segpromp as sp
from segpromp.datasets.real import load_grating

data = load_grating()
train, held_out = data.demos[1:], data.demos[0]  # 12 demos of xyz + quaternion (xyzw); the labels are not used

skill = sp.Skill(quaternion_dims=(3, 4, 5, 6), random_state=0).fit(train)
print(skill.phase_order_)  # the task: reach -> grate -> retreat, found without labels
for phase, (kind, duration) in enumerate(zip(skill.kinds_, skill.durations_)):
    print(f"phase {phase}: {kind}, typical duration {duration.typical:.0f} steps")

run = skill.generate(start=held_out[0])  # a new execution from the held-out demo's first pose
print(f"start error {np.linalg.norm(run.trajectory[0, :3] - held_out[0, :3]):.1e} m, "
      f"quaternions unit to {np.abs(np.linalg.norm(run.trajectory[:, 3:], axis=1) - 1).max():.1e}")
sampled = skill.generate(start=held_out[0], sample=True, random_state=1)  # one draw, durations included

print("wrote", sp.plotting.save_figure(sp.plotting.plot_skill_rollout([d[:, :3] for d in train], run), "results/examples/skill_rollout.png"))
print("wrote", sp.plotting.save_figure(sp.plotting.plot_skill(skill), "results/examples/skill_phases.png"))
print("wrote", skill.save("results/examples/grating.skill.npz"))
