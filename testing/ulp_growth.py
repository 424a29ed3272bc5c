"""How far a last-bit difference at every period carries a run: the tolerance of an equality between
two paths of one run whose last bits differ at each step (a batched twin against single objects,
numpy over runs against Pinocchio).

nudged_every_period(): within it, every robot (kb_tissue_sim.plant.Plant) moves its joint positions
by 1 ulp after each period. Once two paths' last bits differ, their roundings part and their gap
grows as this nudged run's does (how much depends on the computation: Maxwell's lag, whose terms
are tau/dt times its force, carries it furthest); a tolerance of TIMES that growth holds on any CPU.
Measured on the batched study (0.3 s, a Maxwell run): the nudged single run moves 4.5e-10 of its
scale; the batched run is 3.0e-10 from the single one on an AMD EPYC (AVX2) and 1.0e-9 on an
AVX-512 one.
"""
from __future__ import annotations

import contextlib

import numpy as np

from d2m2_description.model import tool_kinematics
from kb_tissue_sim import plant

TIMES = 10


@contextlib.contextmanager
def nudged_every_period():
    advance = plant.Plant.advance

    def nudged(self, wrench, f_contact):
        advance(self, wrench, f_contact)
        self.state = type(self.state)(q=np.nextafter(self.state.q, np.inf), v=self.state.v)
        self.tool = tool_kinematics(self.model, self.data, self.state.q, self.state.v)

    plant.Plant.advance = nudged
    try:
        yield
    finally:
        plant.Plant.advance = advance
