"""What the closed-loop scenario tests share about a run_scenario run."""

from pathlib import Path

IN_PROCESS = ('--transport', 'inprocess')


def assert_complete_ros_run(summary: dict) -> None:
    """A ROS run's bag is whole: no NaN or inf in any message, every control topic at
    least 90 % of the samples, the results folder complete."""
    assert summary['non_finite_messages'] == 0, summary['non_finite_topics']
    counts = summary['message_counts']
    for topic in ('/joint_states', '/joint_commands', '/ground_truth/odom', '/posture',
                  '/posture_rate', '/cmd_vel', '/odom', '/contact_forces/fl'):
        assert counts.get(topic, 0) >= 0.9 * summary['samples'], topic
    folder = Path(summary['_folder'])
    for name in ('summary.json', 'timeseries.csv', 'attitude.png', 'trajectory.png',
                 'steering.png', 'contact_loads.png', 'bag/bag_0.mcap', 'bag/metadata.yaml'):
        assert (folder / name).is_file(), name
