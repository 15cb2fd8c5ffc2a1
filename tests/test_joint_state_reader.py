"""coman_ros.joint_state.JointStateReader on decoded wire messages (coman_ros.cdr): the in-order fast path, taken
when a message carries the same name list object as an earlier accepted one, gives what the general path gives
and rejects what it rejects, leaving the values untouched."""
from __future__ import annotations

import numpy as np

from coman_description import load_description
from coman_ros.cdr import JointStateDecoder, JointStateEncoder
from coman_ros.joint_state import JointStateReader

DESC = load_description()
FIELDS = ("position", "velocity", "effort")


def _encoded(names, values):
    enc = JointStateEncoder(names)
    for field, v in zip(FIELDS, values):
        np.copyto(getattr(enc, field), v)
    return enc.data()


def test_fast_path_matches_the_general_path_and_rejects_bad_values_unchanged():
    rng = np.random.default_rng(0)
    names = list(DESC.joint_names)
    decoder = JointStateDecoder()
    fast = JointStateReader(names, fields=FIELDS)
    for k in range(20):
        values = rng.normal(size=(3, len(names)))
        msg = decoder.decode(_encoded(names, values))
        assert fast.read(msg) is None
        if k:
            assert fast._in_order is msg.name  # the fast path was taken
        general = JointStateReader(names, fields=FIELDS)
        assert general.read(decoder.decode(_encoded(names, values))) is None
        for field, v in zip(FIELDS, values):
            np.testing.assert_array_equal(fast.values[field], v)
            np.testing.assert_array_equal(general.values[field], v)
    kept = {f: fast.values[f].copy() for f in FIELDS}
    bad = rng.normal(size=(3, len(names)))
    bad[1, 7] = np.nan
    assert "NaN" in fast.read(decoder.decode(_encoded(names, bad)))
    bad[1, 7], bad[2, 3] = 0.0, np.inf
    assert "NaN or inf" in fast.read(decoder.decode(_encoded(names, bad)))
    for f in FIELDS:
        np.testing.assert_array_equal(fast.values[f], kept[f])


def test_a_reordered_name_list_is_mapped_by_name():
    names = list(DESC.joint_names)
    decoder = JointStateDecoder()
    reader = JointStateReader(names, fields=FIELDS)
    ordered = np.arange(3 * len(names), dtype=float).reshape(3, -1)
    assert reader.read(decoder.decode(_encoded(names, ordered))) is None
    order = np.random.default_rng(1).permutation(len(names))
    shuffled = [names[i] for i in order]
    assert reader.read(decoder.decode(_encoded(shuffled, ordered[:, order] + 1.0))) is None
    for field, v in zip(FIELDS, ordered + 1.0):
        np.testing.assert_array_equal(reader.values[field], v)
    assert reader.read(decoder.decode(_encoded(names, ordered))) is None  # back to the in-order list
    np.testing.assert_array_equal(reader.values["effort"], ordered[2])


def test_the_dot_product_finiteness_check_agrees_with_numpys():
    import array
    import warnings

    from coman_ros.finite import all_finite

    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NaN or inf is an answer, never a warning in a node's log
        for n in (0, 1, 7, 29, 256, 257, 400):
            for bad in (None, np.nan, np.inf, -np.inf):
                values = rng.uniform(-1.0, 1.0, n) * (1e308 if n % 2 else 1.0)  # huge values too
                if bad is not None and n:
                    values[rng.integers(n)] = bad
                expected = bool(np.isfinite(values).all())
                assert all_finite(values) is expected and all_finite(array.array("d", values)) is expected
        assert all_finite(np.array([-0.0, 5e-324, -1e308])) and all_finite([])
