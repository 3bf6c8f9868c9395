"""Teach-in on the virtual servo bus: positions set by the test, as a person would by hand."""


from humotion.hardware.link import ServoLink
from humotion.hardware.servo_map import default_servo_map_path, load_servo_map
from humotion.hardware.units import radians_to_ticks
from humotion.hardware.virtual_bus import VirtualServoBus
from humotion.pipeline.teach import record_keys
from humotion.yamlfile import load_yaml

POSES = [
    {},
    {"r_sho_pitch": -1.2, "r_sho_roll": -0.4, "r_el": 0.6},
    {"l_sho_pitch": 1.0, "l_el": -0.5, "head_pan": 0.3},
]


def test_record_keys_reads_hand_set_poses(tmp_path):
    servo_map = load_servo_map(default_servo_map_path("humo20"))
    out = tmp_path / "keys.yaml"
    with VirtualServoBus(servo_map.ids, baudrate=servo_map.baudrate) as bus:
        def next_key(n):
            if n == len(POSES):
                return False
            assert not any(s.torque_on for s in bus.servos.values()), "torque must be off while posing"
            for joint, rad in POSES[n].items():
                s = servo_map[joint]
                bus.servos[s.id].set_present_position(radians_to_ticks(s, rad))
            return True

        poses = record_keys(ServoLink(servo_map, bus.port), "humo20", out, next_key=next_key, say=lambda m: None)
    assert len(poses) == 3
    for want, got in zip(POSES, poses):
        for joint, rad in want.items():
            assert abs(got[joint] - rad) < 0.002, joint  # within about one tick
    doc = load_yaml(out)
    assert [k["time"] for k in doc["keys"]] == [0.0, 1.5, 3.0]
    assert doc["keys"][1]["robot_pose"]["robot"] == "humo20"
    assert abs(doc["keys"][1]["robot_pose"]["angles"]["r_sho_pitch"] + 1.2) < 0.002
