"""cable_sim.state: the flat and hybrid layouts defined once (the kernels import them)."""
import numpy as np

from cable_sim.state import (OR0, OV0, OW0, OX0, PAYLOAD_SIZE, PER_VEHICLE, hybrid_size, offsets,
                             state_size, vehicle_offsets)


def test_the_slices_tile_the_hybrid_vector_and_agree_with_the_kernels_offsets():
    for n in (1, 3, 12):
        o = offsets(n)
        assert [o[k].start for k in ("x0", "v0", "R0", "W0")] == [OX0, OV0, OR0, OW0]
        covered = np.concatenate([np.arange(hybrid_size(n))[s] for s in o.values()])
        np.testing.assert_array_equal(covered, np.arange(hybrid_size(n)))       # no gap, no overlap
        assert o["W"].stop == state_size(n) and o["q"].start == PAYLOAD_SIZE
        assert vehicle_offsets(n) == tuple(o[name].start for name, _ in PER_VEHICLE)


def test_dynamics_does_not_import_the_integrators():
    """The tableaus have their own module: no dynamics <-> integrators cycle (anywhere in
    dynamics.py, a function's late import included)."""
    import ast

    import cable_sim.dynamics as dyn
    tree = ast.parse(open(dyn.__file__).read())
    imported = {(node.module or "") for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    assert not {m for m in imported if m.split(".")[-1] == "integrators"}, imported
