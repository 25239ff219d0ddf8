"""Every robur_msgs type imports and survives CDR serialisation field by field."""
import importlib
import math
import pathlib
import random

import pytest

MSG_DIR = pathlib.Path(__file__).resolve().parents[1] / 'robur_msgs'
MESSAGES = sorted(p.stem for p in (MSG_DIR / 'msg').glob('*.msg'))
SERVICES = sorted(p.stem for p in (MSG_DIR / 'srv').glob('*.srv'))


def sample(type_name: str, rng: random.Random):
    """A random value of a rosidl field type (nested messages filled recursively)."""
    if type_name.startswith('sequence<'):
        inner = type_name[len('sequence<'):-1].split(',')[0]
        return [sample(inner, rng) for _ in range(rng.randint(1, 4))]
    if type_name in ('double', 'float'):
        return rng.uniform(-1e3, 1e3) if type_name == 'double' else float(rng.randint(-1000, 1000)) / 8
    if type_name == 'boolean':
        return rng.random() < 0.5
    if type_name in ('uint8', 'octet'):
        return rng.randint(0, 255)
    if type_name.startswith('int'):
        bits = int(type_name[3:])
        return rng.randint(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    if type_name.startswith('uint'):
        return rng.randint(0, 2 ** int(type_name[4:]) - 1)
    if type_name == 'string':
        return ''.join(rng.choice('abcxyz_ θϕ') for _ in range(rng.randint(0, 12)))
    pkg, name = type_name.split('/')
    return fill(getattr(importlib.import_module(f'{pkg}.msg'), name)(), rng)


def fill(msg, rng):
    for field, type_name in msg.get_fields_and_field_types().items():
        setattr(msg, field, sample(type_name, rng))
    return msg


def as_tree(msg):
    """A message as nested dicts and lists, for an exact comparison."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {f: as_tree(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)):
        return [as_tree(v) for v in msg]
    return msg


def round_trip(cls, seed):
    from rclpy.serialization import deserialize_message, serialize_message
    original = fill(cls(), random.Random(seed))
    copy = deserialize_message(serialize_message(original), cls)
    assert as_tree(copy) == as_tree(original)
    assert copy == original


@pytest.mark.parametrize('name', MESSAGES)
def test_message_round_trips(name):
    cls = getattr(importlib.import_module('robur_msgs.msg'), name)
    for seed in range(20):
        round_trip(cls, seed)


@pytest.mark.parametrize('name', SERVICES)
def test_service_parts_round_trip(name):
    srv = getattr(importlib.import_module('robur_msgs.srv'), name)
    for part in (srv.Request, srv.Response):
        for seed in range(20):
            round_trip(part, seed)


def test_all_interfaces_are_listed():
    assert {'WingState', 'MechanismState', 'DriveStatus', 'DrivesStatus'} <= set(MESSAGES)
    assert {'SetFlightRegime', 'InjectFault'} <= set(SERVICES)


def test_fault_codes_are_distinct_named_constants():
    from robur_msgs.msg import DriveStatus
    codes = {k: v for k, v in vars(DriveStatus).items() if k.startswith('FAULT_')}
    assert codes['FAULT_NONE'] == 0 and len(set(codes.values())) == len(codes) >= 6
    assert all(not math.isnan(v) for v in codes.values())
