"""coman_ros.limb_command: which limbs a command names, checked once per name list; and the decoder of a topic with
several publishers (coman_ros.cdr, `layouts`). No DDS."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from coman_description import LIMBS, load_description
from coman_ros.cdr import JointStateDecoder, JointStateEncoder
from coman_ros.limb_command import CommandLayouts

DESC = load_description()


def test_a_command_names_whole_limbs_in_any_order():
    layouts = CommandLayouts(DESC)
    limbs, slots = layouts.of(list(DESC.joint_names))
    assert limbs == LIMBS and (slots == np.arange(DESC.n_joints)).all()
    names = list(DESC.limbs["left_arm"])[::-1] + list(DESC.limbs["waist"])
    limbs, slots = layouts.of(names)
    assert limbs == ("waist", "left_arm")  # in LIMBS order, whatever the message's
    assert [DESC.joint_names[i] for i in slots] == names


@pytest.mark.parametrize("names, reason", [
    ([], "names no joint"),
    (["WaistLat", "WaistSag"], "only part of limb waist"),
    ([*DESC.limbs["waist"], DESC.limbs["right_arm"][0]], "only part of limb right_arm"),
    ([*DESC.limbs["waist"], "NoSuchJoint"], "unknown joint 'NoSuchJoint'"),
    ([*DESC.limbs["waist"], DESC.limbs["waist"][0]], "appears twice"),
])
def test_a_command_naming_part_of_a_limb_or_no_joint_of_the_robot_is_refused(names, reason):
    result = CommandLayouts(DESC).of(names)
    assert isinstance(result, str) and reason in result


def test_the_layouts_remembered_are_bounded():
    layouts = CommandLayouts(DESC, capacity=3)
    lists = [list(DESC.limbs[limb]) for limb in LIMBS]
    for names in lists * 3:
        assert layouts.of(names)[0] == (LIMBS[lists.index(names)],)
        assert len(layouts._known) <= 3


def test_a_decoder_of_several_publishers_keeps_each_ones_names():
    """Five publishers of different names alternate on one topic: each message decodes as the reference
    deserialiser reads it, and each publisher's names are parsed once (the same list object after)."""
    decoder = JointStateDecoder(layouts=len(LIMBS))
    encoders = {limb: JointStateEncoder(DESC.limbs[limb]) for limb in LIMBS}
    seen = {}
    for k in range(3 * len(LIMBS)):
        limb = LIMBS[k % len(LIMBS)]
        enc = encoders[limb]
        enc.set_stamp(1_000_000 * k)
        enc.effort[:] = k
        view = decoder.decode(enc.data())
        assert list(view.name) == list(DESC.limbs[limb]) and view.stamp_ns == 1_000_000 * k
        assert (view.effort == k).all()
        if limb in seen:
            assert view.name is seen[limb]
        seen[limb] = view.name
    # a sixth layout pushes out the oldest: still decoded right
    msg = JointState(name=["a", "b"], position=[1.0, 2.0], velocity=[], effort=[])
    view = decoder.decode(serialize_message(msg))
    assert list(view.name) == ["a", "b"] and list(view.position) == [1.0, 2.0] and len(view.velocity) == 0
    assert list(decoder.decode(encoders["waist"].data()).name) == list(DESC.limbs["waist"])
