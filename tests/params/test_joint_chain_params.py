"""The [joints] description (issue 27): validated groups, strict TOML, errors naming field, value and rule."""

import dataclasses
import tomllib

import pytest

from tsmdob.params import ConfigError, dumps_toml
from tsmdob.params.joints import (
    IdlerWrap,
    Joint,
    JointChain,
    JointMotor,
    JointTendon,
    joint_chain_params_from_dict,
    joint_chain_params_to_dict,
    planar_wrist,
)


def _data():
    return joint_chain_params_to_dict(planar_wrist())


def test_toml_round_trip_gives_the_same_chain():
    p = planar_wrist()
    text = dumps_toml(joint_chain_params_to_dict(p))
    assert joint_chain_params_from_dict(tomllib.loads(text), name=p.name) == p


def test_a_tendon_keeps_its_own_groups_through_toml():
    p = planar_wrist()
    fr = dataclasses.replace(p.friction, coulomb_coefficient=0.05)
    t = dataclasses.replace(p.chain.tendons[2], friction=fr)
    p2 = p.replace(chain=dataclasses.replace(p.chain, tendons=(*p.chain.tendons[:2], t, *p.chain.tendons[3:])))
    back = joint_chain_params_from_dict(tomllib.loads(dumps_toml(joint_chain_params_to_dict(p2))))
    assert back.tendon_groups(2)[2].coulomb_coefficient == 0.05
    assert back.tendon_groups(3)[2].coulomb_coefficient == p.friction.coulomb_coefficient


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["joints"]["joint"][0].update(inertia_kg_m2=-1e-6),
     r"joints.joint\['pitch'\].inertia_kg_m2 must be > 0, got -1e-06"),
    (lambda d: d["joints"]["joint"][0].update(stiffness=1.0), r"unknown key joints.joint\[0\].stiffness"),
    (lambda d: d["joints"]["tendon"][0].update(side=2), r"joints.tendon\['pitch_a'\].side must be 1 or -1, got 2"),
    (lambda d: d["joints"]["tendon"][0].update(motor="m_yaw"),
     r"joints.tendon\['pitch_a'\].motor must name a joints.motor \(m_pitch, m_grip\), got 'm_yaw'"),
    (lambda d: d["joints"]["tendon"][0].update(wraps=[{"joint": "grip", "side": 1}]),
     r"wraps\[0\].joint must name a joint proximal to 'pitch' \(none\), got 'grip'"),
    (lambda d: d["joints"]["tendon"][2].update(wraps=[{"joint": "pitch", "side": 1, "idler": 1}]),
     r"wraps\[0\].idler must be < 1"),
    (lambda d: d["joints"]["tendon"][1].update(side=1),
     r"joints.joint\['pitch'\] must be pulled both ways.*got sides \[1\]"),
    (lambda d: d.pop("friction"), r"missing section \[friction\]"),
    (lambda d: d.update(link={}), r"unknown section \[link\]"),
])
def test_errors_name_the_field_the_value_and_the_rule(edit, message):
    data = _data()
    edit(data)
    with pytest.raises(ConfigError, match=message):
        joint_chain_params_from_dict(data)


def test_the_description_is_general_in_the_number_of_joints():
    joints = tuple(Joint(f"j{k}", 1e-6, 0.003, idler_radii_m=(0.002,)) for k in range(4))
    tendons = []
    for k in range(4):
        for side in (1, -1):
            wraps = tuple(IdlerWrap(f"j{i}", side) for i in range(k))
            tendons.append(JointTendon(f"t{k}{'ab'[side < 0]}", "m", side, f"j{k}", side, wraps=wraps))
    ch = JointChain(joints, (JointMotor("m", 0.01),), tuple(tendons))
    assert len(ch.tendons) == 8 and ch.joint_index("j3") == 3
    with pytest.raises(ValueError, match=r"wraps must wrap each idler once"):
        JointChain(joints, (JointMotor("m", 0.01),),
                   (*tendons, JointTendon("x", "m", 1, "j2", 1, wraps=(IdlerWrap("j0", 1), IdlerWrap("j0", -1)))))


def test_the_shipped_example_reads_as_the_preset():
    from pathlib import Path

    from tsmdob.params import read_toml

    path = Path(__file__).parents[2] / "docs" / "examples" / "planar_wrist.toml"
    assert joint_chain_params_from_dict(read_toml(path), name="planar_wrist") == planar_wrist()
