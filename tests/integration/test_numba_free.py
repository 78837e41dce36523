"""The numba-free reading path: the closed loop (plant + payload, cable and
attitude controllers, sanm_bringup.analysis.numpy_loop) run with NUMBA_DISABLE_JIT=1,
so that every kernel runs as the plain Python it is written in, equals the
compiled run. Short (40 control periods of Group B with SANM: every stage,
the disturbances and the adaptive laws are exercised) because plain Python
kernels are ~100x slower."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

STEPS = 40
SCRIPT = f"""
import sys
import numpy as np
from sanm_bringup.analysis.numpy_loop import NumpyLoop
from sanm_bringup.common.scenarios import scenario_params
loop = NumpyLoop(scenario_params("group_b", {{"sanm": {{"enabled": True}}}}))
for _ in range({STEPS}):
    loop.step()
tr = loop.trace.arrays()
np.savez(sys.argv[1], state=loop.plant.state_vector, e_x=tr["e_x"], e_R=tr["e_R"], e_q=tr["e_q"],
         m0_hat=tr["m0_hat"], J0_hat=tr["J0_hat"], W_x=loop.pc.estimates["W_x"], W_R=loop.pc.estimates["W_R"])
"""


def _run(tmp_path, disable: bool) -> dict:
    out = tmp_path / f"jit_{'off' if disable else 'on'}.npz"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable else "0")
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(out)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    with np.load(out) as z:
        return dict(z)


def test_closed_loop_without_numba_equals_the_compiled_one(tmp_path):
    plain, compiled = _run(tmp_path, True), _run(tmp_path, False)
    assert plain.keys() == compiled.keys()
    for k in plain:
        assert plain[k].shape == compiled[k].shape, k
        assert np.all(np.isfinite(plain[k])), k
        # the controllers' outputs agree to the last bits (measured: 0 to 2e-15); the plant
        # state after 200 physics steps to ~1e-12 relative (measured 3.5e-12 on a quadrotor
        # rate of 2.6 rad/s): compiled libm calls (sin, cos, sqrt) and Python's round alike
        # but not always identically, and the stiff quadrotor attitude amplifies a last bit
        tol = 1e-10 if k == "state" else 1e-12
        np.testing.assert_allclose(plain[k], compiled[k], rtol=0, atol=tol, err_msg=k)
    # the run is not trivial: the adaptive estimates moved
    assert np.ptp(compiled["m0_hat"], axis=0).max() > 0
