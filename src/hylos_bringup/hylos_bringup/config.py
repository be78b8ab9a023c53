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
