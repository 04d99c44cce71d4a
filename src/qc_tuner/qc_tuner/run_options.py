"""How and where a tuning runs, and what it writes: everything the tuner's parameters say that
does not change its result (``TuningSettings`` holds what does). ROS-free."""

from dataclasses import dataclass

__all__ = ['RunOptions']


@dataclass(frozen=True)
class RunOptions:
    """The tuner's run options, read once from its parameters (``tuner_settings``)."""

    backend: str = 'middleware'     # ``middleware`` (node sets over DDS) or ``offline``
    workers: tuple = ('',)          # node set namespaces ('' for a set without one)
    controller: str = 'controller'  # the node of each set that answers ``state``
    connect_timeout: float = 30.0   # wall time for the workers to connect [s]
    answer_timeout: float = 5.0     # wall time a worker has to answer a request [s]
    episode_timeout: float = 60.0   # wall time an episode may take [s]
    score_from: str = 'trajectory'  # ``trajectory`` or ``state`` (the streams)
    offline_first: bool = False     # search offline, confirm the best over DDS
    refine_iterations: int = 0      # a second search around the best; 0: none
    validation_seeds: tuple = ()    # the other seeds of the random roads judged on
    skyhook_bounds: tuple = ()      # (lower, upper) damping the skyhook is fitted in [N s/m]
    pareto_points: int = 0          # road-holding weights of a Pareto sweep; 0: none
    output: str = 'tuning_result.yaml'
    checkpoint: str = ''            # written after every iteration
    resume: bool = False            # continue the run saved in ``checkpoint``
    overwrite: bool = False         # replace an existing output and its checkpoint
    record_best: bool = True        # re-run the best on a worker and record it
    best_episode_bag: str = ''
    validation_bag: str = ''
    pareto_plot: str = ''           # PNG of the Pareto sweep
    linear_plot: str = ''           # PNG of the linear view ('' without an ISO 8608 road)
