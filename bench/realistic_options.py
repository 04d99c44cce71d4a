"""What the realistic car does to the paper's LQR: one node set over DDS, each option alone and
together, on a ledge, a drop and an ISO 8608 road, in one run.

    python bench/realistic_options.py            # about 1.5 min

The passive car runs with and without lift-off; the paper's LQR (Q = 1000 I, R = 1e-4 on the
absolute state) runs on the ideal car, with a
2.5 kN force limit, a 20 ms actuator lag, wheel lift-off, and all three; the deflection LQR runs
on the exact state and, as LQG, on a Kalman filter's estimate from noisy sensors. For each:
ITSE (e = z1 - zr), ISO 2631-1 Wk RMS body acceleration, peak suspension travel, RMS dynamic tyre
load over the static load, peak applied force and time airborne, as the plant ran them.
"""

import os
import sys

import numpy as np
import rclpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench import bench_environment  # noqa: E402
from qc_bringup.scenarios import PLANT_IDEAL  # noqa: E402
from qc_controller.lqg import DEFAULT_SENSOR_NOISE  # noqa: E402

ROADS = {
    'a 0.1 m ledge up': ({'profile': 'pothole', 'amplitude': 0.1, 'start_time': 0.5}, 3.0),
    'a 0.1 m drop': ({'profile': 'pothole', 'amplitude': -0.1, 'start_time': 0.5}, 3.0),
    'ISO 8608 C, 20 m/s': ({'profile': 'iso8608', 'iso_class': 'C', 'speed': 20.0, 'seed': 1,
                            'start_time': 0.0}, 10.0),
}
PAPER_LQR = {'state_source': 'state', 'state_convention': 'absolute',
             'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4}
DEFLECTION_LQR = {**PAPER_LQR, 'state_convention': 'deflection'}
PASSIVE = {'state_source': 'state', 'state_convention': 'absolute', 'lqr_q_diag': [0.0] * 4,
           'lqr_r': 0.0, 'gains': [0.0] * 4}
CASES = [  # (name, plant, controller)
    ('passive car', {}, PASSIVE),
    ('passive car, wheel lift-off', {'tire_lift_off': True}, PASSIVE),
    ('paper LQR, ideal car', {}, PAPER_LQR),
    ('+ force limit 2.5 kN', {'force_limit': 2500.0}, PAPER_LQR),
    ('+ actuator lag 20 ms', {'actuator_time_constant': 0.02}, PAPER_LQR),
    ('+ wheel lift-off', {'tire_lift_off': True}, PAPER_LQR),
    ('+ all three', {'force_limit': 2500.0, 'actuator_time_constant': 0.02,
                     'tire_lift_off': True}, PAPER_LQR),
    ('deflection LQR, exact state', {}, DEFLECTION_LQR),
    ('deflection LQG, noisy sensors', {'noise_std': list(DEFAULT_SENSOR_NOISE)},
     {**DEFLECTION_LQR, 'state_source': 'estimator'}),
]


def main():
    from qc_analysis.ride_metrics import acting_force
    from qc_client.processes import SetProcesses
    from qc_client.sil_client import SilClient
    from qc_common.spin import make_hot_group, spinner_for
    from qc_model.exact_step import ActuatorTyreOptions
    from qc_model.vehicle import vehicle_preset
    from qc_tuner.objectives import episode_metrics

    log_dir, env = bench_environment('qc_realistic_', '91')
    car = vehicle_preset('table1')
    dt = 0.001
    with SetProcesses(plant={'autostart': False, 'dt': dt}, log_dir=log_dir, env=env):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('bench_realistic', context=context)
        spinner = spinner_for(node, make_hot_group())
        client = SilClient(node, spinner)
        try:
            client.wait_until_connected(30.0)
            for road_name, (road, duration) in ROADS.items():
                client.set_parameters('road', road)
                print(f'\n{road_name}, {duration:g} s, dt {dt} s\n')
                print('| car and controller | ITSE [m² s²] | Wk RMS [m/s²] | peak travel [mm] '
                      '| RMS tyre load / static | peak applied [N] | airborne [s] |')
                print('|---|---:|---:|---:|---:|---:|---:|')
                for name, plant, controller in CASES:
                    plant = {**PLANT_IDEAL, **plant}
                    client.set_parameters('plant', {**plant, 'duration': duration})
                    client.set_parameters('controller', controller)
                    result = client.run_episode(name)
                    options = ActuatorTyreOptions.from_parameters(plant)
                    m = episode_metrics(car, 'z1-zr', result.time, result.positions,
                                        result.velocities, result.force, options)
                    applied = acting_force(result.force, dt, options)
                    print(f'| {name} | {m["itse"]:.4g} | {m["wk_rms"]:.3g} | '
                          f'{1e3 * m["travel_peak"]:.1f} | {m["tyre_load_rms_ratio"]:.3f} | '
                          f'{np.abs(applied).max():.0f} | {result.status.time_airborne:.3f} |',
                          flush=True)
        finally:
            client.close()
            spinner.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)


if __name__ == '__main__':
    main()
