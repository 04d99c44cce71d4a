"""The JointState CDR codec against rclpy's own serialisation; the lock-step state machine;
episode messages; road profiles."""

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from qc_common import topics
from qc_common.cdr import (
    JointStateLayout,
    decode_expected,
    decode_joint_state,
    encode_time,
    read_stamp_ns,
)
from qc_common.episode import (
    EpisodeFinished,
    EpisodeStarted,
    Outcome,
    RoadRequest,
    parse_road_request,
    parse_status,
)
from qc_model.exact_step import ExactStep
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset
from qc_plant.lockstep import LockstepEpisode
from qc_road.profiles import RoadProfile


@pytest.mark.parametrize('layout, fields', [
    (topics.state_layout(), dict(position=(0.1, -0.2, 3e-9), velocity=(1.5, -2.5, 0.0))),
    (topics.road_layout(), dict(position=(0.05,), velocity=(-0.7,))),
    (topics.actuator_layout(), dict(effort=(-1234.5,))),
])
@pytest.mark.parametrize('stamp_ns', [0, 1_000_000, 12_345_678_901])
def test_encoding_is_what_rclpy_reads(layout, fields, stamp_ns):
    data = layout.encode(stamp_ns, **fields)
    msg = deserialize_message(data, JointState)
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp_ns
    assert tuple(msg.name) == layout.names
    for name in ('position', 'velocity', 'effort'):
        assert tuple(getattr(msg, name)) == fields.get(name, ())
    assert read_stamp_ns(data) == stamp_ns


@pytest.mark.parametrize('steps', [1, 3, 200])
def test_a_look_ahead_as_arrays_is_what_rclpy_writes_and_reads(steps):
    rng = np.random.default_rng(steps)
    heights, rates = rng.normal(0, 0.01, steps), rng.normal(0, 0.1, steps)
    layout = topics.lookahead_layout(steps)
    data = layout.encode_arrays(12_345_678_901, heights, rates)
    msg = deserialize_message(data, JointState)
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 345_678_901
    assert tuple(msg.name) == layout.names and list(msg.effort) == []
    assert list(msg.position) == list(heights) and list(msg.velocity) == list(rates)
    stamp, position, velocity, effort = layout.decode_arrays(data)
    assert stamp == 12_345_678_901 and effort.size == 0
    assert list(position) == list(heights) and list(velocity) == list(rates)
    # what rclpy writes (its own padding), another N, cut short: left to the full decoder, as
    # ``decode`` leaves them
    written = serialize_message(msg)
    assert layout.decode_arrays(written) is None and layout.decode(written) is None
    assert topics.lookahead_layout(steps + 1).decode_arrays(data) is None
    assert layout.decode_arrays(data[:-8]) is None


def test_decoding_what_rclpy_writes():
    msg = JointState(name=['a', 'bb', 'ccc'], position=[1.0, 2.0], velocity=[],
                     effort=[math.inf, -0.0, 5.0, 6.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 8
    msg.header.frame_id = 'base_link'
    decoded = decode_joint_state(serialize_message(msg))
    assert decoded.stamp_ns == 7_000_000_008
    assert decoded.frame_id == 'base_link'
    assert decoded.name == ('a', 'bb', 'ccc')
    assert decoded.position == (1.0, 2.0) and decoded.velocity == ()
    assert decoded.effort[0] == math.inf and decoded.effort[2:] == (5.0, 6.0)


def test_layout_with_frame_id_and_tolerant_decoding():
    tagged = JointStateLayout(['road'], frame_id='3f2a9c0d1b7e')
    data = tagged.encode(5, (0.1,), (0.2,))
    assert deserialize_message(data, JointState).header.frame_id == '3f2a9c0d1b7e'
    plain = topics.road_layout()
    assert plain.decode(data) is None  # not the plain layout: full decode path
    fields, reason = decode_expected(plain, data, 'road', {'', '3f2a9c0d1b7e'})
    assert reason == '' and fields[:3] == (5, (0.1,), (0.2,))
    fields, reason = decode_expected(plain, data, 'road', {''})
    assert fields is None and 'another episode' in reason
    fields, reason = decode_expected(plain, plain.encode(5, (math.nan,), (0.0,)), 'road')
    assert fields is None and 'non-finite' in reason
    fields, reason = decode_expected(topics.actuator_layout(), data, 'actuator_force')
    assert fields is None and "expected names ['actuator']" in reason


def test_decoding_many_messages_at_once_equals_what_rclpy_reads():
    layout = topics.state_layout()
    rng = np.random.default_rng(3)
    stamps_in = [(k // 7) * 10**9 + (k * 4_000_037) % 10**9 for k in range(200)]
    messages = [layout.encode(stamp, rng.normal(size=3), rng.normal(size=3))
                for stamp in stamps_in]
    stamps, arrays = layout.decode_many(messages)
    expected = [deserialize_message(data, JointState) for data in messages]
    assert stamps.tolist() == [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                               for m in expected]
    assert arrays['position'].tolist() == [list(m.position) for m in expected]
    assert arrays['velocity'].tolist() == [list(m.velocity) for m in expected]
    assert set(arrays) == {'position', 'velocity'}
    assert stamps.tolist() == stamps_in
    # one message of another layout (other names, a frame_id, cut short, or rclpy's own
    # serialisation, whose padding bytes are not zero): no batch answer at all
    tagged = JointStateLayout(layout.names, frame_id='e1').encode(0, (0,) * 3, (0,) * 3)
    for odd in (layout.encode(0, (0,) * 3, (0,) * 3).replace(b'roa', b'roA'), tagged,
                messages[0][:-8], serialize_message(expected[0])):
        assert layout.decode_many(messages[:3] + [odd]) is None
    stamps, arrays = layout.decode_many([])
    assert stamps.shape == (0,) and arrays['position'].shape == (0, 3)


def test_road_request_parsing():
    request = RoadRequest('abc', 1_000_000, 32)
    assert parse_road_request(request.to_json()) == request
    for bad in ('{}', '{"episode_id": "a", "dt_ns": 0, "until_step": 3}',
                '{"episode_id": "a", "dt_ns": 1e999, "until_step": 3}',
                '{"episode_id": "a", "dt_ns": 1000, "until_step": -1}', '[1]'):
        with pytest.raises(ValueError):
            parse_road_request(bad)


def test_clock_encoding():
    msg = deserialize_message(encode_time(3_000_000_005), Clock)
    assert (msg.clock.sec, msg.clock.nanosec) == (3, 5)


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00', b'\x07\x07\x00\x00' + bytes(40),
                                  JointStateLayout(['a']).encode(0, (1.0,), (2.0,))[:-5]])
def test_malformed_bytes_raise_value_error(data):
    with pytest.raises(ValueError):
        decode_joint_state(data)


def test_episode_messages_round_trip():
    started = EpisodeStarted('run 1', 0.001, 5.0, 'abc123')
    finished = EpisodeFinished('run 1', Outcome.DIVERGED, 10, 10, 0.01, 0.2, 'x too large',
                               0.0042)
    assert parse_status(started.to_json()) == started
    assert parse_status(finished.to_json()) == finished
    for bad in ('', 'null', '{"event": "paused"}', '{"event": "finished", "episode": "a"}'):
        with pytest.raises(ValueError):
            parse_status(bad)


def make_episode(steps=3, limit=10.0):
    vehicle = vehicle_preset('table1')
    return LockstepEpisode('t', ExactStep(quarter_car(vehicle), vehicle, 0.001), steps, limit)


def test_lockstep_needs_both_inputs_in_order():
    run = make_episode()
    assert run.offer_force(0, 1.0)  # no state 0 yet: refused
    assert run.offer_road(1_000_000, 0.0, 0.0)  # out of order: refused
    assert run.offer_road(0, 0.0, 0.0) == ''
    assert run.state_ready and not run.step_ready
    assert run.offer_road(1_000_000, 0.01, 0.0) == ''
    assert run.offer_road(2_000_000, 0.02, 0.0) == ''  # the road may run ahead
    assert not run.step_ready
    assert 'expected 0 ns' in run.offer_force(5, 1.0)  # wrong stamp: refused with reason
    assert run.offer_force(0, 100.0) == ''
    assert run.step_ready
    assert run.advance() is None and run.k == 1 and run.road == (0.01, 0.0)
    assert run.offer_force(1_000_000, 0.0) == '' and run.step_ready
    assert run.advance() is None
    assert not run.step_ready  # the road for step 2 -> 3 has not come


def test_lockstep_ends_done_and_diverged():
    run = make_episode(steps=1)
    run.offer_road(0, 0.0, 0.0)
    run.offer_road(1_000_000, 0.0, 0.0)
    run.offer_force(0, 0.0)
    assert run.advance() is Outcome.DONE
    run = make_episode(steps=5, limit=1e-9)
    run.offer_road(0, 0.0, 0.0)
    run.offer_road(1_000_000, 0.0, 0.0)
    run.offer_force(0, 1e6)
    assert run.advance() is Outcome.DIVERGED


def test_road_profiles():
    t = np.array([0.0, 0.49, 0.5, 0.75, 1.0, 1.2])
    h, r = RoadProfile('pothole', 0.1, 0.5).sample(t)
    np.testing.assert_array_equal(h, [0, 0, 0.1, 0.1, 0.1, 0.1])
    h, r = RoadProfile('bump', 0.05, 0.5, length=0.5).sample(t)
    np.testing.assert_allclose(h, [0, 0, 0, 0.05, 0, 0], atol=1e-15)
    np.testing.assert_allclose(r[3], 0.0, atol=1e-15)
    np.testing.assert_allclose(r[2], 0.05 * math.pi / 0.5)
    h, r = RoadProfile('rough', 0.02, 0.0, frequency=2.0).sample(t)
    np.testing.assert_allclose(h, 0.02 * np.sin(4 * math.pi * t), atol=1e-15)
    np.testing.assert_allclose(r, 0.02 * 4 * math.pi * np.cos(4 * math.pi * t))
    assert RoadProfile('flat').sample(3.0) == (0.0, 0.0)
    with pytest.raises(ValueError, match="allowed: 'flat', 'pothole', 'bump', 'rough'"):
        RoadProfile('cobbles')
    with pytest.raises(ValueError, match='length'):
        RoadProfile('bump', length=0.0)
