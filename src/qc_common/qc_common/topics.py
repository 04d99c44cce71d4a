"""Topic names and the JointState layouts on them (contract section 5). Names are relative, so
``--ros-args -r __ns:=/car1`` moves a whole set."""

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from qc_common.cdr import JointStateLayout
from qc_model.conventions import SENSOR_NAMES

JOINT_STATE_TYPE = JointState
JOINT_STATE_TYPE_NAME = 'sensor_msgs/msg/JointState'
CLOCK_TYPE = Clock

ROAD_PROFILE = 'road_profile'
STATE = 'state'
ACTUATOR_FORCE = 'actuator_force'
ACTUATOR_APPLIED = 'actuator_applied'
SENSORS = 'sensors'
STATE_ESTIMATE = 'state_estimate'
# the road the wheel meets at steps k+1..k+N, from a plant with lookahead_time > 0
ROAD_LOOKAHEAD = 'road_lookahead'
START_EPISODE = 'start_episode'
STOP_EPISODE = 'stop_episode'
EPISODE_STATUS = 'episode_status'
ROAD_REQUEST = 'road_request'
# JSON of every node's parameters for an episode, from whoever runs it (main job, tuner)
EPISODE_SETTINGS = 'episode_settings'
CLOCK = '/clock'
# an ended episode's states and forces in one message (qc_common.trajectory_msg)
EPISODE_TRAJECTORY = 'episode_trajectory'
# the plant's batches of what it sent and took, for the live view (qc_common.tap)
STREAM_TAP = 'stream_tap'

EPISODE_TOPICS = (ROAD_PROFILE, STATE, ACTUATOR_FORCE, EPISODE_STATUS, EPISODE_SETTINGS)
"""What a recording of a set's episodes holds (the main job's, the tuner's best episode)."""
REALISTIC_TOPICS = (ACTUATOR_APPLIED, SENSORS, STATE_ESTIMATE, ROAD_LOOKAHEAD)
"""What a recording adds when the realistic model is of interest (the plant's sensors and
applied force and an estimating controller's estimate, each published only while read; the
plant's look-ahead, published while it is on)."""


RECORDED_TOPICS = EPISODE_TOPICS + REALISTIC_TOPICS
"""What the main job and the launch file record (the plant's ``record_topics`` by default)."""
LIVE_TOPICS = (STATE, ACTUATOR_FORCE, ROAD_PROFILE, EPISODE_STATUS, SENSORS, STATE_ESTIMATE,
               ACTUATOR_APPLIED)
"""What the live view serves (the last three where they exist)."""


def in_namespace(namespace: str, names=EPISODE_TOPICS) -> list:
    """``names`` under ``namespace`` (``''`` or ``/``: the root)."""
    return [f'{namespace.rstrip("/")}/{name}' for name in names]

ROAD_NAMES = ('road',)
STATE_NAMES = ('sprung_mass', 'unsprung_mass', 'road')
ACTUATOR_NAMES = ('actuator',)


def road_layout(episode_id: str = '') -> JointStateLayout:
    """``road_profile``: position zr [m], velocity zr' [m/s]; frame_id the episode's id."""
    return JointStateLayout(ROAD_NAMES, position=True, velocity=True, effort=False,
                            frame_id=episode_id)


def state_layout() -> JointStateLayout:
    """``state``: positions z1, z2, zr [m], velocities z1', z2', zr' [m/s]."""
    return JointStateLayout(STATE_NAMES, position=True, velocity=True, effort=False)


def actuator_layout() -> JointStateLayout:
    """``actuator_force``: effort u [N]."""
    return JointStateLayout(ACTUATOR_NAMES, position=False, velocity=False, effort=True)


def lookahead_layout(steps: int) -> JointStateLayout:
    """``road_lookahead``: positions zr_{k+1} .. zr_{k+N} [m], velocities their zr' [m/s],
    named ``road+1`` .. ``road+N`` (steps ahead of the stamp)."""
    return JointStateLayout(lookahead_names(steps), position=True, velocity=True, effort=False)


def lookahead_names(steps: int) -> tuple:
    return tuple(f'road+{j}' for j in range(1, steps + 1))


def sensors_layout() -> JointStateLayout:
    """``sensors``: positions body_acceleration, wheel_acceleration [m/s^2],
    suspension_deflection [m]."""
    return JointStateLayout(SENSOR_NAMES, position=True, velocity=False, effort=False)
