"""model_report prints the three tables of issue 2 item 5 and handles its options."""

import pytest
from hylos_description.geometry import default_geometry_path

from hylos_posture import model_report


def test_report_prints_the_tables(capsys):
    assert model_report.main(['--config', str(default_geometry_path())]) == 0
    out = capsys.readouterr().out
    assert 'Gruebler m_g = 10' in out
    assert 'general configuration and ground' in out
    assert 'eta_s = 30 deg' in out
    for theta in ('0', '45', '90'):
        assert f'\n{theta:>11}  ' in out
    assert 'Inverse velocity' in out and 'residual' in out


def test_help_and_bad_config(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        model_report.main(['--help'])
    assert exit_info.value.code == 0
    assert '--config' in capsys.readouterr().out
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    geometry: {lx: -1}\n')
    assert model_report.main(['--config', str(bad)]) == 2
    assert 'missing geometry parameters' in capsys.readouterr().err
