"""Batched twins of the simulated world (issue 17, the batch contract in docs/STUDIES.md): the plant
with its robot guard and command delay, and the tissue contact, each over a leading run axis N,
tested equal to N single objects (kb_tissue_sim/test/test_batch_world.py)."""
