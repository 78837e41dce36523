from sanm_common.lockstep import StepJoin


def test_fires_once_per_complete_step_and_answers_repeats():
    published, computed = [], []
    j = StepJoin(["a", "b"], lambda k, ins: computed.append(k) or f"out{k}", published.append)
    j.offer("a", 0, 1)
    assert published == []
    j.offer("b", 0, 2)
    assert computed == [0] and published == ["out0"]
    j.offer("a", 0, 1)            # a resend of step 0: answered from cache
    assert computed == [0] and published == ["out0", "out0"]
    j.offer("b", 1, 3)
    j.offer("a", 1, 4)
    assert computed == [0, 1] and published[-1] == "out1"
    j.offer("a", 0, 1)            # older than the last answered step: dropped
    assert published == ["out0", "out0", "out1"]


def test_incomplete_old_steps_are_discarded():
    published = []
    j = StepJoin(["a", "b"], lambda k, ins: k, published.append, keep=2)
    for k in range(5):
        j.offer("a", k, k)
    assert len(j.pending) <= 3
    j.offer("b", 4, 0)
    assert published == [4] and j.pending == {}


def test_the_inputs_a_step_needs_can_be_changed():
    """(The payload node needs only the state in real time: join.keys = ["state"].)"""
    published = []
    j = StepJoin(["state", "cables"], lambda k, ins: sorted(ins), published.append)
    j.keys = ["state"]
    assert j.keys == ["state"]
    j.offer("state", 0, 1)
    assert published == [["state"]]
