import numpy as np
import pytest
from hylos_description.geometry import Geometry, load_default_geometry


def test_default_geometry_matches_design():
    geometry = load_default_geometry()
    assert (geometry.lx, geometry.ly, geometry.l1, geometry.l2) == (0.22, 0.30, 0.20, 0.20)
    assert geometry.wheel_radius == 0.06
    assert geometry.total_mass == pytest.approx(12.0)
    np.testing.assert_allclose(geometry.hips[:, 0], [0.11, 0.11, -0.11, -0.11])
    np.testing.assert_allclose(geometry.hips[:, 1], [0.15, -0.15, 0.15, -0.15])


@pytest.mark.parametrize('key, value', [('l1', -0.2), ('wheel_radius', float('nan')),
                                        ('lx', 'wide')])
def test_bad_value_names_the_key(key, value):
    parameters = {'geometry.' + k: v for k, v in
                  dict(lx=0.22, ly=0.3, l1=0.2, l2=0.2, wheel_radius=0.06,
                       wheel_width=0.03).items()}
    parameters['geometry.' + key] = value
    base = load_default_geometry()
    rest = {f'mass.{k}': getattr(base, f'mass_{k}') for k in ('platform', 'link1', 'link2',
                                                                'wheel')}
    rest.update({'nominal.alpha': base.alpha_nominal, 'nominal.beta': base.beta_nominal})
    for name in ('alpha_min', 'alpha_max', 'beta_min', 'beta_max', 'steer_min', 'steer_max',
                 'leg_rate', 'wheel_rate', 'steer_rate', 'leg_effort', 'wheel_effort',
                 'steer_effort'):
        rest[f'limits.{name}'] = getattr(base, name)
    with pytest.raises(ValueError, match=key):
        Geometry.from_parameters({**parameters, **rest})


def test_missing_key_is_reported():
    with pytest.raises(ValueError, match='geometry.lx'):
        Geometry.from_parameters({'geometry': {'ly': 0.3}})
