"""What the laws that see the road ahead cost: the MPC's solve time per step, and the lock-step's
rate with each law, over DDS, in one run.

1. The MPC's solve (OSQP) per step at a horizon of 50 steps (0.2 s at 4 ms), in the loop of the
   plant's exact step on the realistic car (2 kN, 10 ms lag, lift-off) over a 0.12 m pot-hole
   and 10 s of ISO 8608 class C at 20 m/s: median and p99 [ms], steps that fell back to the
   preview LQ, peak travel against the 0.15 m it plans within.
2. One node set over DDS (dt 1 ms, the main job's): steps/s of ``state_feedback`` without
   look-ahead (the baseline), ``preview_lq`` without and with 0.2 s of
   look-ahead (200 samples) and ``mpc`` at 4 ms with 0.2 s (50 samples), each as the ratio to
   the baseline and to the preview LQ without look-ahead, measured in the same run; each
   node's resident memory after the first and the last round (flat: nothing grows).
   The laws take turns within each round, so a round's ratios are paired (the machine's
   speed drifts by tens of per cent within minutes here); the look-ahead's cost is also
   printed as the median and quartiles of those per-round ratios.

    python bench/mpc_cost.py [--episodes 9] [--steps 4000]    # about 2 min here
"""

import argparse
import os
import statistics
import sys
import time

import numpy as np
import rclpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench import bench_environment, rss_mib  # noqa: E402

WEIGHTS = [712.0, 4814.0, 4.6e-6]  # ./run.sh --tune preview's, 2026-12-25
CAR = {'force_limit': 2000.0, 'actuator_time_constant': 0.01, 'tire_lift_off': True}
ROADS = {'0.12 m pot-hole': ({'profile': 'pothole', 'amplitude': 0.12, 'start_time': 0.5}, 3.0),
         'ISO 8608 C, 20 m/s': ({'profile': 'iso8608', 'iso_class': 'C', 'speed': 20.0,
                                 'seed': 1, 'start_time': 0.0}, 10.0)}


def solve_times():
    """Per road: (solve times [s], fallbacks, peak travel [m]) of the MPC in the loop."""
    from qc_controller.mpc import MpcLaw, MpcLimits
    from qc_model.exact_step import ActuatorTyreOptions, ExactStep
    from qc_model.model import quarter_car
    from qc_model.vehicle import vehicle_preset
    from qc_road.profiles import RoadProfile

    car, dt, ahead = vehicle_preset('table1'), 0.004, 50
    out = {}
    for name, (road, duration) in ROADS.items():
        law = MpcLaw(car, dt, WEIGHTS, ahead, ahead, CAR['actuator_time_constant'],
                     MpcLimits(CAR['force_limit'], 0.15, True))
        steps = round(duration / dt)
        heights, _ = RoadProfile(**road).sample(np.arange(steps + 1 + ahead) * dt)
        stepper = ExactStep(quarter_car(car), car, dt, ActuatorTyreOptions(**CAR))
        x, applied, times, travel = np.zeros(4), 0.0, [], 0.0
        for k in range(steps):
            started = time.perf_counter()
            u = law.force(x, heights[k], heights[k + 1:k + 1 + ahead], applied)
            times.append(time.perf_counter() - started)
            result = stepper.step(x, applied, u, heights[k], heights[k + 1])
            x, applied = result.state, result.applied_force
            travel = max(travel, abs(x[0] - x[2]))
        out[name] = (np.array(times), law.fallbacks, travel)
    return out


LAWS = [  # (name, dt [s], plant, controller)
    ('state_feedback, no look-ahead', 0.001, {}, {'law': 'state_feedback'}),
    ('preview_lq, no look-ahead', 0.001, {}, {'law': 'preview_lq', 'ride_weights': WEIGHTS}),
    ('preview_lq, 0.2 s ahead (200 samples)', 0.001, {'lookahead_time': 0.2},
     {'law': 'preview_lq', 'ride_weights': WEIGHTS}),
    ('mpc, 0.2 s ahead (50 samples at 4 ms)', 0.004, {'lookahead_time': 0.2},
     {'law': 'mpc', 'ride_weights': WEIGHTS, 'mpc_horizon': 50}),
]


WARM_UP_STEPS = 200
"""A short episode after each switch of law: its new subscriptions match (the lock-step waits for
them) before the measured one."""


def loop_rates(episodes, env, log_dir, steps=4000):
    """``({law: [steps/s]}, [{node: RSS MiB} after each round])`` over one node set, the laws
    taken in turn in each of ``episodes`` rounds of one ``steps``-step episode each (a drift of
    the machine's speed falls on all alike)."""
    from qc_client.processes import SetProcesses
    from qc_client.sil_client import SilClient
    from qc_common.spin import make_hot_group, spinner_for

    road, _ = ROADS['ISO 8608 C, 20 m/s']
    rates, memory = {name: [] for name, *_ in LAWS}, []
    with SetProcesses(road=road, plant={'autostart': False, **CAR},
                      controller={'gains': [0.0, 2000.0, 0.0, 0.0],
                                  'state_convention': 'deflection'},
                      log_dir=log_dir, env=env) as nodes:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('bench_mpc', context=context)
        spinner = spinner_for(node, make_hot_group())
        client = SilClient(node, spinner, collect=False)
        try:
            client.wait_until_connected(30.0)
            for i in range(episodes):
                for name, dt, plant, controller in LAWS:
                    lookahead = {'lookahead_time': plant.get('lookahead_time', 0.0)}
                    client.set_parameters('plant', {'dt': dt, 'duration': WARM_UP_STEPS * dt,
                                                    **lookahead})
                    client.set_parameters('controller', controller)
                    client.run_episode(f'warm {name}', 600.0)
                    client.set_parameters('plant', {'duration': steps * dt})
                    status = client.run_episode(f'{name} {i}', 600.0).status
                    rates[name].append(status.steps / status.wall_time)
                memory.append({n.name: rss_mib(n.process.pid) for n in nodes.nodes})
                print(f'  round {i + 1} of {episodes}: ' + ', '.join(
                    f'{rates[name][-1]:.0f}' for name, *_ in LAWS) + ' steps/s', flush=True)
        finally:
            spinner.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)
    return rates, memory


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--episodes', type=int, default=9,
                        help='rounds: one episode of each law per round')
    parser.add_argument('--steps', type=int, default=4000, help='steps of each measured episode')
    args = parser.parse_args()
    started = time.monotonic()
    print('the MPC in the loop of the exact step (horizon 50, the realistic car):', flush=True)
    for name, (times, fallbacks, travel) in solve_times().items():
        print(f'  {name}: solve median {1e3 * np.median(times):.3f} ms, p99 '
              f'{1e3 * np.percentile(times, 99):.3f} ms, max {1e3 * times.max():.1f} ms over '
              f'{times.size} steps; {fallbacks} fell back; peak travel {travel:.4f} m',
              flush=True)
    log_dir, env = bench_environment('qc_bench_mpc_', '71')
    print('the lock-step over DDS (ISO 8608 C, the realistic car):', flush=True)
    rates, memory = loop_rates(args.episodes, env, log_dir, args.steps)
    names = [name for name, *_ in LAWS]
    baseline = statistics.median(rates[names[0]])
    without = statistics.median(rates[names[1]])  # the preview LQ's own, with no look-ahead
    print('\n| law | steps/s (median) | / state_feedback | / preview_lq without look-ahead |\n'
          '|---|---:|---:|---:|')
    for name in names:
        rate = statistics.median(rates[name])
        print(f'| {name} | {rate:.0f} | {rate / baseline:.2f} | {rate / without:.2f} |')
    paired = np.array(rates[names[2]]) / np.array(rates[names[1]])
    low, middle, high = np.percentile(paired, [25, 50, 75])
    print(f'{names[2]} over {names[1]}, paired by round: median {middle:.2f}, quartiles '
          f'{low:.2f}-{high:.2f} over {paired.size} rounds (target >= 0.8)')
    print('resident memory [MiB] after the first and the last round: ' + ', '.join(
        f'{node} {memory[0][node]:.0f} -> {memory[-1][node]:.0f}' for node in sorted(memory[0])))
    print(f'{time.monotonic() - started:.0f} s in all')


if __name__ == '__main__':
    main()
