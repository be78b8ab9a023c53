"""Where bringup's configuration lives: ``config/`` of the source tree when the package is
used from it (tests), else the installed share folder. The one place that resolves it."""

from pathlib import Path


def config_path(*parts: str) -> Path:
    """``config/<parts>`` of hylos_bringup, e.g. ``config_path('nodes.yaml')``."""
    source = Path(__file__).resolve().parents[1] / 'config'
    if source.is_dir():
        return source.joinpath(*parts)
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('hylos_bringup'), 'config', *parts)


def resolve_named_file(name_or_path: str, folder: Path, kind: str) -> Path:
    """A YAML file of ``folder`` named by its stem (``asymmetric``), or a path to any YAML
    file; ValueError naming the ``kind`` (scenario, campaign) and what is available."""
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') or path.parent != Path('.'):
        if not path.is_file():
            raise ValueError(f'{kind} file {name_or_path} does not exist')
        return path
    candidate = folder / f'{name_or_path}.yaml'
    if not candidate.is_file():
        available = ', '.join(sorted(p.stem for p in folder.glob('*.yaml')))
        raise ValueError(f'unknown {kind} {name_or_path!r} (available: {available})')
    return candidate


def node_section(name: str, params_file: str | Path | None = None) -> dict:
    """The ``ros__parameters`` of node ``name`` in a parameter file (nodes.yaml by default),
    empty when the file has no section for it.

    rcl matches a section keyed by the bare node name only against the node at the root
    namespace (``/state_estimator``, not ``/hylos/state_estimator``), so the launch files
    hand each node its section as a dict, which launch_ros passes as ``/**``: the values
    then reach the node under any namespace.
    """
    import yaml

    with open(params_file or config_path('nodes.yaml'), encoding='utf-8') as stream:
        sections = yaml.safe_load(stream) or {}
    return dict((sections.get(name) or {}).get('ros__parameters') or {})


def robot_state_publisher(namespace: str, use_sim_time: bool, remappings) -> list:
    """A robot_state_publisher Node for the URDF of hylos.yaml where the ament index has
    one (a full ROS install), else nothing: the bridge then publishes the link tree
    itself (``publish_link_tf``, docs/visualization.md)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        get_package_prefix('robot_state_publisher')
    except PackageNotFoundError:
        return []
    from hylos_description.geometry import load_default_geometry
    from hylos_description.urdf import robot_urdf
    from launch_ros.actions import Node
    return [Node(package='robot_state_publisher', executable='robot_state_publisher',
                 namespace=namespace, output='screen', remappings=remappings,
                 parameters=[{'robot_description': robot_urdf(load_default_geometry()),
                              'use_sim_time': use_sim_time}])]
