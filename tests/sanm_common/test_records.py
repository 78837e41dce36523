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


def test_record_of_generates_its_dtype_from_the_parameters():
    """A kernel's constants are generated from its parameter classes: every numeric field
    under its own name (a new gain needs no second listing), strings/dicts left out."""
    from dataclasses import dataclass

    from sanm_common.records import params_fields, record_of

    @dataclass(frozen=True)
    class P:
        n: int
        on: bool
        k: float
        kp: np.ndarray
        mode: str
        extra: dict

    p = P(3, True, 0.5, np.arange(6.0).reshape(2, 3), "filtered", {"a": 1})
    fields = params_fields(p)
    assert [f for f, _ in fields] == ["n", "on", "k", "kp"]
    rec = record_of(fields + [("d", 2.0)])
    assert rec.dtype.names == ("n", "on", "k", "kp", "d")
    assert rec.dtype["n"] == np.dtype("i8") and rec.dtype["on"] == np.dtype("i8")
    assert rec.dtype["kp"].shape == (2, 3)
    assert rec[0]["on"] == 1 and rec[0]["k"] == 0.5 and rec[0]["d"] == 2.0
    np.testing.assert_array_equal(rec[0]["kp"], p.kp)
    assert [f for f, _ in params_fields(p, skip=("k",))] == ["n", "on", "kp"]
    with pytest.raises(ValueError, match=r"given twice: \['k'\]"):
        record_of(fields + [("k", 1.0)])
