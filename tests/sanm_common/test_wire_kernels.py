"""wire_kernels.py: the compiled integer-leaf writer is struct's pack_into, byte for byte."""
import numpy as np
import pytest

from sanm_common import prototypes as proto
from sanm_common.cdr import Layout
from sanm_common.wire import type_name
from sanm_common.wire_kernels import plan_fits, put_ints

N = 3
STAMPED = ("header.stamp.sec", "header.stamp.nanosec", "step")


def _cases():
    from sanm_msgs.msg import CableSetpoints, QuadrotorCommand, VehicleSetpoint
    every_cable = [p for i in range(N) for p in (f"cables[{i}].header.stamp.sec", f"cables[{i}].header.stamp.nanosec",
                                                 f"cables[{i}].step", f"cables[{i}].status")]
    return [(CableSetpoints, proto.cable_setpoints(N), STAMPED + tuple(every_cable)),
            (VehicleSetpoint, proto.vehicle_setpoint(2), STAMPED + ("status",)),
            (QuadrotorCommand, proto.command(1), STAMPED + ("status",))]


@pytest.mark.parametrize("case", range(3), ids=["CableSetpoints", "VehicleSetpoint", "QuadrotorCommand"])
def test_put_ints_writes_what_scalars_write_writes(case):
    cls, prototype, paths = _cases()[case]
    lay = Layout.of(type_name(cls), prototype)
    sc = lay.scalars(*paths)
    assert sc.int_plan is not None and sc.int_plan.shape == (len(paths), 2)
    kinds = [kind for p in paths for _off, kind in lay._scalar_leaves(p)]
    # each kind's extremes (uint64: what an int64 holds, as a step counter does), then random
    span = {"uint8": (0, 255), "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1),
            "uint64": (0, 2**63 - 1), "int64": (-2**63, 2**63 - 1)}
    rng = np.random.default_rng(case)
    for trial in range(20):
        vals = [span[k][1] if trial == 0 else span[k][0] if trial == 1 else int(rng.integers(*span[k]))
                for k in kinds]
        a, b = lay.new_buffer(), lay.new_buffer()
        sc.write(a, *vals)
        u8 = np.frombuffer(b, np.uint8)
        assert plan_fits(u8, sc.int_plan)
        put_ints(u8, sc.int_plan, np.array(vals, np.int64))
        assert bytes(a) == bytes(b)
        assert sc.read(b) == tuple(vals)


def test_a_plan_of_float_leaves_is_none_and_a_misfit_is_seen():
    from sanm_msgs.msg import VehicleSetpoint
    lay = Layout.of(type_name(VehicleSetpoint), proto.vehicle_setpoint(1))
    assert lay.scalars("u.x", "step").int_plan is None
    plan = lay.scalars(*STAMPED).int_plan
    assert not plan_fits(np.zeros(int(plan[:, 0].max()), np.uint8), plan)
