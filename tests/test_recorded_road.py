"""``profile: file``: a recorded road from CSV (time or distance) or from a bag's road_profile."""

import numpy as np
import pytest

from qc_common import topics
from qc_road.profiles import RoadProfile


def test_a_time_csv_is_linear_between_samples_and_relative_to_its_first(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text('time,height\n0.0,0.05\n1.0,0.15\n2.0,0.05\n')
    road = RoadProfile('file', file=str(path), start_time=0.5)
    height, rate = road.sample(np.array([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 9.0]))
    np.testing.assert_allclose(height, [0.0, 0.0, 0.05, 0.1, 0.05, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rate, [0.0, 0.1, 0.1, -0.1, -0.1, 0.0, 0.0], atol=1e-15)


def test_a_distance_csv_is_driven_at_the_roads_speed(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text('distance,height\n0,0\n10,0.2\n')
    road = RoadProfile('file', file=str(path), start_time=0.0, speed=5.0)
    assert road.sample(1.0) == pytest.approx((0.1, 0.1))


def test_a_bags_road_profile_is_read_up_to_its_next_episode(tmp_path):
    from qc_bag.bag_writer import BagWriter

    layout = topics.road_layout('e1')
    with BagWriter(str(tmp_path / 'bag')) as writer:
        writer.add_topic('/car/road_profile', 'sensor_msgs/msg/JointState')
        for episode in (0, 1):
            for k in range(11):
                height = (0.01 * k) if episode == 0 else 5.0
                writer.write('/car/road_profile', layout.encode(k * 10**8, (height,), (0.0,)),
                             10**9 * episode + k * 10**6)
    road = RoadProfile('file', file=str(tmp_path / 'bag'), start_time=0.0)
    np.testing.assert_allclose(road.sample(np.array([0.25, 1.0, 5.0]))[0], [0.025, 0.1, 0.1])


@pytest.mark.parametrize('content, reason', [
    (None, 'No such file'),
    ('t,z\n0,0\n1,1\n', 'expected time,height'),
    ('time,height\n0,0\n0,1\n', 'strictly increasing'),
    ('time,height\n0,0\n1,x\n', 'not a road CSV')])
def test_a_bad_road_file_is_refused_naming_it(tmp_path, content, reason):
    path = tmp_path / 'road.csv'
    if content is not None:
        path.write_text(content)
    with pytest.raises(ValueError, match=reason):
        RoadProfile('file', file=str(path))
    with pytest.raises(ValueError, match="needs file ="):
        RoadProfile('file')
