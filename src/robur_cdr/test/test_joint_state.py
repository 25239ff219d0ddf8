"""JointState read from its CDR bytes: the fields rclpy's deserialisation gives, or None."""
import math
import random

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from robur_cdr.joint_state import JointStateFields, read_joint_state

USUAL = ['motor_1', 'motor_2', 'motor_3', 'motor_4']


def random_message(rng):
    msg = JointState()
    msg.header.stamp.sec = rng.randrange(0, 2 ** 31)
    msg.header.stamp.nanosec = rng.randrange(0, 10 ** 9)
    msg.header.frame_id = ''.join(rng.choice('ab_/') for _ in range(rng.randrange(0, 10)))
    n = rng.randrange(0, 7)
    msg.name = (USUAL if rng.random() < 0.3 else
                [''.join(rng.choice('xyz_1é') for _ in range(rng.randrange(0, 9)))
                 for _ in range(n)])
    values = [rng.choice((rng.uniform(-10, 10), math.nan, math.inf, -0.0, 1e308))
              for _ in range(3 * 6)]
    for field in ('position', 'velocity', 'effort'):
        k = rng.choice((0, n, len(msg.name), rng.randrange(0, 6)))
        setattr(msg, field, [values.pop() for _ in range(k)])
    return msg


def same(a, b):
    return [float(x).hex() for x in a] == [float(x).hex() for x in b]     # (NaN, -0.0)


def key(command):
    """A comparable form of a ``JointStateFields`` (NaN equal to NaN)."""
    return (command.stamp_ns, command.name,
            *([float(x).hex() for x in v] for v in command[2:]))


def test_fields_equal_rclpys_deserialisation_bit_for_bit():
    rng = random.Random(3)
    usual = 0
    for _ in range(400):
        raw = serialize_message(random_message(rng))
        got, want = read_joint_state(raw, USUAL), JointStateFields.of(deserialize_message(raw,
                                                                                    JointState))
        assert got is not None
        assert got.stamp_ns == want.stamp_ns and got.name == want.name
        assert all(same(getattr(got, f), getattr(want, f))
                   for f in ('position', 'velocity', 'effort'))
        usual += got.name is USUAL
    assert usual > 50       # the usual names taken without decoding


def test_truncated_or_big_endian_bytes_give_none():
    rng = random.Random(4)
    for _ in range(50):
        raw = serialize_message(random_message(rng))
        whole = key(read_joint_state(raw, USUAL))
        for cut in range(0, len(raw) - 1):
            got = read_joint_state(raw[:cut], USUAL)
            # a prefix either fails or, cut in trailing padding, reads the same message
            assert got is None or key(got) == whole
        assert read_joint_state(b'\x00\x00' + raw[2:], USUAL) is None     # CDR_BE


def test_the_usual_reader_reads_what_read_joint_state_does(monkeypatch):
    from robur_cdr import joint_state
    rng = random.Random(5)
    reader = joint_state.UsualReader(USUAL)
    for _ in range(300):
        msg = random_message(rng)
        if rng.random() < 0.3:      # the usual layout: names, and a value of each per name
            msg.name = USUAL
            for field in ('position', 'velocity', 'effort'):
                setattr(msg, field, [rng.uniform(-10, 10) for _ in USUAL])
        raw = serialize_message(msg)
        for cut in (len(raw), len(raw) - 8, rng.randrange(len(raw))):
            want = read_joint_state(raw[:cut], USUAL)
            got = reader.read(raw[:cut])
            assert (got is None) == (want is None)
            assert got is None or key(got) == key(want)
    usual = serialize_message(JointState(name=USUAL, position=[1.0] * 4, velocity=[2.0] * 4,
                                         effort=[3.0] * 4))
    monkeypatch.setattr(joint_state, 'read_joint_state', None)    # one struct read, no other
    assert key(reader.read(usual)) == (0, USUAL, *([float(k).hex()] * 4 for k in (1, 2, 3)))


def test_the_usual_reader_ignores_the_padding_bytes(monkeypatch):
    from robur_cdr import joint_state
    names = ['motor_1', 'dihedral', 'x']        # padded after 'dihedral' and 'x'
    reader = joint_state.UsualReader(names)
    msg = JointState(name=names, position=[1.0] * 3, velocity=[2.0] * 3, effort=[3.0] * 3)
    raw = bytearray(serialize_message(msg))
    for k, byte in enumerate(joint_state._names_mask(names)):
        if byte == 0:                           # (CDR leaves padding unspecified)
            raw[20 + k] = 0xAB
    raw[17:20] = b'\xcd' * 3                    # after the frame_id
    monkeypatch.setattr(joint_state, 'read_joint_state', None)
    got = reader.read(bytes(raw))
    assert got.name is names and key(got)[2:] == tuple([float(k).hex()] * 3 for k in (1, 2, 3))
    raw[21] ^= 1                                # a name's count: not the usual layout
    monkeypatch.undo()
    assert joint_state.UsualReader(names).read(bytes(raw)) is None
