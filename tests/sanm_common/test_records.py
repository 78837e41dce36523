"""sanm_common.records: the kernel contract's records."""
import numpy as np
import pytest

from sanm_common import records


def test_fresh_records_are_never_handed_out_twice_and_their_views_are_the_fields():
    dt = np.dtype([("f", "f8"), ("M", "f8", (3,)), ("R", "f8", (3, 3)), ("a", "f8", (4, 3)),
                   ("v", "f8", (3,)), ("W", "f8", (3, 5)), ("n", "f8", (4,)), ("g", "f8")])
    fresh = records.FreshRecords(dt, rows=4)
    taken = [fresh.take() for _ in range(10)]          # across three blocks
    for k, (rec, flat, _key) in enumerate(taken):
        assert rec.shape == (1,) and rec.dtype == dt and flat.shape == (dt.itemsize // 8,)
        flat[:] = k + np.arange(flat.size)               # the flat memory is the record's
    for k, (rec, flat, key) in enumerate(taken):       # none was overwritten by a later take
        np.testing.assert_array_equal(flat, k + np.arange(flat.size))
        views = records.FreshRecords.views(key)
        assert list(views) == list(dt.names)
        for name in dt.names:
            np.testing.assert_array_equal(views[name], rec[0][name], err_msg=name)
            assert np.shape(views[name]) == dt.fields[name][0].shape
    rec, _flat, key = taken[5]
    records.FreshRecords.views(key)["a"][2, 1] = -1.0   # a view, not a copy
    assert rec[0]["a"][2, 1] == -1.0


def test_flat_index_gathers_fields_and_rows():
    dt = np.dtype([("x", "f8", (3,)), ("u", "f8", (2, 3))])
    rec = records.record(dt)
    flat = records.flat(rec)
    flat[:] = np.arange(9.0)
    np.testing.assert_array_equal(flat[records.flat_index(dt, ["u", "x"])], [3, 4, 5, 6, 7, 8, 0, 1, 2])
    np.testing.assert_array_equal(flat[records.flat_index(dt, ["u"], row=1)], [6, 7, 8])


def test_memory_state_round_trip_and_reserved_names():
    class Owner(records.Memory):
        def __init__(self):
            self.memory = records.record(np.dtype([("k", "i8"), ("w", "f8", (2,))]))
    o = Owner()
    o.memory["w"] = [1.0, 2.0]
    s = o.state()
    o.memory["w"] = 0.0
    o.set_state(s)
    np.testing.assert_array_equal(o.memory["w"][0], [1.0, 2.0])
    with pytest.raises(ValueError, match="T"):
        records.record(np.dtype([("T", "f8", (3,))]))
