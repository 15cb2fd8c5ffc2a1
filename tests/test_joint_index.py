"""coman_description.joint_index: the one mapping from a message's joint names to a reader's slots."""
from __future__ import annotations

import numpy as np
import pytest

from coman_description.joint_index import JointIndex


def test_slots_of_our_joints_in_any_order_and_minus_one_for_known_others():
    index = JointIndex(["a", "b"], known_names=["a", "b", "c"])
    np.testing.assert_array_equal(index.slots(["c", "b", "a"]), [-1, 1, 0])
    assert index.missing(["c", "b", "a"]) is None
    np.testing.assert_array_equal(index.slots(["b", "c"]), [1, -1])
    assert index.missing(["b", "c"]) == "missing joints: a"


def test_refused_lists_say_why():
    index = JointIndex(["a", "b"], known_names=["a", "b", "c"])
    assert index.slots(["a", "a"]) == "joint 'a' appears twice"
    assert index.slots(["a", "x"]) == "unknown joint 'x'"
    assert JointIndex(["a", "b"]).slots(["a", "c"]) == "unknown joint 'c'"  # known names default to ours
    assert index.slots([]).size == 0 and index.missing([]) == "missing joints: a, b"


def test_the_mapping_is_cached_per_name_list_and_refusals_are_not():
    index = JointIndex(["a", "b"])
    first = index.slots(["b", "a"])
    assert index.slots(["b", "a"]) is first  # the same list again: no new mapping
    assert isinstance(index.slots(["b", "b"]), str)
    assert index.slots(["b", "a"]) is first  # a refused list did not replace the cached one


def test_a_reader_of_repeated_or_unknown_joints_is_a_programming_error():
    with pytest.raises(ValueError, match="repeat"):
        JointIndex(["a", "a"])
    with pytest.raises(ValueError, match="not among the known"):
        JointIndex(["a", "z"], known_names=["a", "b"])
