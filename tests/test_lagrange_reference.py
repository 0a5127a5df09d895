"""The Pinocchio model layer against an independent symbolic Lagrange derivation (sympy).

The reference (tests/reference/dh_lagrange.py) builds M from the link Jacobians, C from the
Christoffel symbols of M and g from the potential energy, straight from the DH tables of the
data files — the thesis's own route — and shares no code with the package's URDF or model.
"""

import numpy as np
import pytest
from reference.dh_lagrange import DHLink, lagrange_model

import flapwing_pin as fp


def _reference(spec):
    """The reference model of a spec; COM tables read as measured from the proximal joint."""
    assert spec.com_reference == "proximal_joint"
    links, rows = [], []
    for link in spec.links:
        proximal = np.array([link.a, link.d * np.sin(link.alpha), link.d * np.cos(link.alpha)])
        links.append(DHLink(d=link.d, a=link.a, alpha=link.alpha, mass=link.mass,
                            inertia=link.inertia, com=tuple(np.array(link.com) - proximal)))
        row = np.zeros(len(spec.actuated_joints))
        if link.mimic is None:
            row[spec.actuated_joints.index(link.joint)] = link.sign
        else:
            row[spec.actuated_joints.index(link.mimic.joint)] = link.sign * link.mimic.multiplier
        rows.append(row)
    return lagrange_model(links, np.array(rows), gravity=-spec.gravity[2])


@pytest.mark.parametrize("name", ["daedalus", "larus"])
def test_pinocchio_matches_symbolic_lagrange(name, rng):
    model = fp.load_prototype(name)
    ref = _reference(model.spec)
    for _ in range(25):
        q = model.random_configuration(rng)
        v = rng.uniform(-3, 3, model.nv)
        M_ref = ref.mass_matrix(q)
        np.testing.assert_allclose(model.mass_matrix(q), M_ref, rtol=1e-9,
                                   atol=1e-9 * np.abs(M_ref).max())
        cv_ref = ref.coriolis_matrix(q, v) @ v
        np.testing.assert_allclose(model.coriolis_matrix(q, v) @ v, cv_ref, rtol=1e-9,
                                   atol=1e-9 * (np.abs(cv_ref).max() + 1e-12))
        g_ref = ref.gravity(q)
        np.testing.assert_allclose(model.gravity(q), g_ref, rtol=1e-9,
                                   atol=1e-9 * np.abs(g_ref).max())
        np.testing.assert_allclose(model.coriolis_matrix(q, v), ref.coriolis_matrix(q, v),
                                   rtol=1e-9, atol=1e-9 * (np.abs(M_ref).max() * 3))


def test_larus_alpha2_variant_also_matches(rng):
    """The thesis's symbolic Table 2.7 reading (α2 = π/2) as a variant, checked the same way."""
    spec = fp.load_spec("larus").replace_link("link2", alpha=np.pi / 2)
    model = fp.load_prototype(spec)
    ref = _reference(spec)
    for _ in range(5):
        q = model.random_configuration(rng)
        np.testing.assert_allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=1e-9,
                                   atol=1e-12)
        np.testing.assert_allclose(model.gravity(q), ref.gravity(q), rtol=1e-9, atol=1e-12)
