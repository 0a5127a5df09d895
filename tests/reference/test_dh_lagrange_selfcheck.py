"""Self-checks of the symbolic Lagrange reference against closed-form results.

Nothing here compares the reference with its own output: cases (1) and (2)
use hand formulas, case (3) uses identities that any correct Lagrangian
model must satisfy (symmetry/positivity of M, skew-symmetry of Mdot - 2C,
g = dV/dq, Lagrange's equations by finite differences of the energies).
"""

from __future__ import annotations

import numpy as np
import pytest

from .dh_lagrange import DHLink, lagrange_model

# Tolerance for quantities evaluated in closed form on both sides (pure
# rounding error, scales O(1..10)).
EXACT_RTOL = 1e-12
EXACT_ATOL = 1e-12
# Central differences with step H: truncation O(H^2 * |f'''|) ~ 1e-12 and
# rounding O(eps * |f| / H) ~ 1e-10, so 1e-7 leaves a wide safety margin
# while still catching any wrong term (those are O(1e-2) or larger here).
H = 1e-6
FD_ATOL = 1e-7


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def _random_inertia(rng: np.random.Generator, scale: float = 1e-2) -> tuple:
    """Physically valid (triangle-inequality) inertia with random principal axes."""
    a, b = rng.uniform(0.5, 1.0, size=2) * scale
    c = rng.uniform(abs(a - b) + 0.1 * scale, a + b)
    rot = _rot(2, rng.uniform(-np.pi, np.pi)) @ _rot(1, rng.uniform(-np.pi, np.pi))
    rot = rot @ _rot(0, rng.uniform(-np.pi, np.pi))
    inertia = rot @ np.diag([a, b, c]) @ rot.T
    inertia = 0.5 * (inertia + inertia.T)
    return tuple(tuple(float(x) for x in row) for row in inertia)


def _random_link(rng: np.random.Generator, alpha: float) -> DHLink:
    return DHLink(
        d=float(rng.uniform(-0.3, 0.3)),
        a=float(rng.uniform(0.05, 0.4)),
        alpha=float(alpha),
        mass=float(rng.uniform(0.2, 2.0)),
        inertia=_random_inertia(rng),
        com=tuple(float(x) for x in rng.uniform(-0.2, 0.2, size=3)),
    )


# ---------------------------------------------------------------------------
# (1) single link rotating about the vertical z0
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.0, 0.7, np.pi / 2])
def test_single_link_about_vertical_axis(alpha: float) -> None:
    rng = np.random.default_rng(1)
    m, r = 1.3, 0.27
    inertia = _random_inertia(rng)
    link = DHLink(d=0.0, a=0.0, alpha=alpha, mass=m, inertia=inertia, com=(r, 0.0, 0.0))
    model = lagrange_model([link], np.eye(1), gravity=9.81)

    # The joint axis z0 seen in frame 1 is Rx(alpha)^T e_z = (0, sin a, cos a);
    # for alpha = 0 this reduces to the textbook M = I_zz + m r^2.
    n = np.array([0.0, np.sin(alpha), np.cos(alpha)])
    m_expected = n @ np.asarray(inertia) @ n + m * r**2
    if alpha == 0.0:
        assert m_expected == pytest.approx(inertia[2][2] + m * r**2, rel=1e-15)

    for q0, v0 in rng.uniform(-np.pi, np.pi, size=(5, 2)):
        q, v = np.array([q0]), np.array([v0])
        np.testing.assert_allclose(model.mass_matrix(q), [[m_expected]], rtol=EXACT_RTOL)
        np.testing.assert_allclose(model.gravity(q), [0.0], atol=EXACT_ATOL)
        np.testing.assert_allclose(model.coriolis_matrix(q, v), [[0.0]], atol=EXACT_ATOL)
        np.testing.assert_allclose(
            model.kinetic_energy(q, v), 0.5 * m_expected * v0**2, rtol=EXACT_RTOL
        )
        np.testing.assert_allclose(model.potential_energy(q), 0.0, atol=EXACT_ATOL)
        np.testing.assert_allclose(
            model.com_positions(q)[0], [r * np.cos(q0), r * np.sin(q0), 0.0], atol=EXACT_ATOL
        )


# ---------------------------------------------------------------------------
# (2) planar two-link arm in a vertical plane (Spong, Robot Modeling and
#     Control, sec. 7.4.2 "planar elbow manipulator")
# ---------------------------------------------------------------------------
#
# Construction: a massless first DH link with alpha_1 = pi/2 whose angle the
# coupling pins to zero turns the base z axis into z1 = -y0, i.e. a
# horizontal joint axis. Links 2 and 3 (a = l1, l2, alpha = 0) then form the
# textbook planar arm in the x0-z0 plane, joint angles measured from the
# horizontal x0 towards +z0, gravity -z0 in the plane of motion.
#
# In DH frame i the link lies along -x_i from the frame origin (its distal
# end), so a COM at distance lc from the proximal joint sits at x = lc - l.
# Any inertia tensor works: the angular velocity is along z_i only, so just
# I_zz (about the COM, parallel to the joint axis) enters, as in the book.


def _planar_arm(d1: float, a1: float):
    rng = np.random.default_rng(2)
    l1, l2, lc1, lc2 = 0.45, 0.35, 0.2, 0.15
    m1, m2 = 1.7, 0.9
    in1, in2 = _random_inertia(rng), _random_inertia(rng)
    zero3 = ((0.0, 0.0, 0.0),) * 3
    links = [
        DHLink(d=d1, a=a1, alpha=np.pi / 2, mass=0.0, inertia=zero3, com=(0.0, 0.0, 0.0)),
        DHLink(d=0.0, a=l1, alpha=0.0, mass=m1, inertia=in1, com=(lc1 - l1, 0.0, 0.0)),
        DHLink(d=0.0, a=l2, alpha=0.0, mass=m2, inertia=in2, com=(lc2 - l2, 0.0, 0.0)),
    ]
    coupling = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    params = dict(l1=l1, l2=l2, lc1=lc1, lc2=lc2, m1=m1, m2=m2, I1=in1[2][2], I2=in2[2][2])
    return lagrange_model(links, coupling, gravity=9.81), params


def _textbook_planar(p: dict, q: np.ndarray, v: np.ndarray, g: float = 9.81):
    """Spong eqs. (7.81)-(7.86): M, C (Christoffel form) and g of the planar elbow."""
    l1, lc1, lc2, m1, m2, i1, i2 = (p[k] for k in ("l1", "lc1", "lc2", "m1", "m2", "I1", "I2"))
    c2 = np.cos(q[1])
    m11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + i1 + i2
    m12 = m2 * (lc2**2 + l1 * lc2 * c2) + i2
    m22 = m2 * lc2**2 + i2
    h = -m2 * l1 * lc2 * np.sin(q[1])
    mass = np.array([[m11, m12], [m12, m22]])
    cor = np.array([[h * v[1], h * v[1] + h * v[0]], [-h * v[0], 0.0]])
    grav = np.array(
        [
            (m1 * lc1 + m2 * l1) * g * np.cos(q[0]) + m2 * lc2 * g * np.cos(q[0] + q[1]),
            m2 * lc2 * g * np.cos(q[0] + q[1]),
        ]
    )
    return mass, cor, grav


@pytest.mark.parametrize(("d1", "a1"), [(0.0, 0.0), (0.25, -0.1)])
def test_planar_two_link_matches_textbook(d1: float, a1: float) -> None:
    model, p = _planar_arm(d1, a1)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, size=2)
        v = rng.uniform(-3.0, 3.0, size=2)
        mass, cor, grav = _textbook_planar(p, q, v)
        np.testing.assert_allclose(model.mass_matrix(q), mass, rtol=EXACT_RTOL, atol=EXACT_ATOL)
        np.testing.assert_allclose(
            model.coriolis_matrix(q, v), cor, rtol=EXACT_RTOL, atol=EXACT_ATOL
        )
        np.testing.assert_allclose(model.gravity(q), grav, rtol=EXACT_RTOL, atol=EXACT_ATOL)


def test_planar_two_link_kinematics() -> None:
    d1, a1 = 0.25, -0.1
    model, p = _planar_arm(d1, a1)
    l1, l2, lc1, lc2 = p["l1"], p["l2"], p["lc1"], p["lc2"]
    rng = np.random.default_rng(4)
    base = np.array([a1, 0.0, d1])
    for q in rng.uniform(-np.pi, np.pi, size=(5, 2)):
        s1, c1 = np.sin(q[0]), np.cos(q[0])
        s12, c12 = np.sin(q.sum()), np.cos(q.sum())
        frames = model.frame_transforms(q)
        assert len(frames) == 3
        elbow = base + l1 * np.array([c1, 0.0, s1])
        tip = elbow + l2 * np.array([c12, 0.0, s12])
        np.testing.assert_allclose(frames[1][:3, 3], elbow, atol=EXACT_ATOL)
        np.testing.assert_allclose(frames[2][:3, 3], tip, atol=EXACT_ATOL)
        # Joint axis of the planar arm is -y0 (see the construction note).
        np.testing.assert_allclose(frames[2][:3, 2], [0.0, -1.0, 0.0], atol=EXACT_ATOL)
        coms = model.com_positions(q)
        np.testing.assert_allclose(coms[1], base + lc1 * np.array([c1, 0, s1]), atol=EXACT_ATOL)
        np.testing.assert_allclose(coms[2], elbow + lc2 * np.array([c12, 0, s12]), atol=EXACT_ATOL)
        v_pot = 9.81 * (p["m1"] * coms[1][2] + p["m2"] * coms[2][2])
        np.testing.assert_allclose(model.potential_energy(q), v_pot, rtol=EXACT_RTOL)


# ---------------------------------------------------------------------------
# (3) identities at seeded random states of a general 5-link coupled chain
#     (its first three links in the fast tier: each 5-link derivation takes
#     about 12 s, each 3-link one about 1 s)
# ---------------------------------------------------------------------------

# Mixed twists: exact multiples of pi/2 (the project's chains) and generic
# values (so no accidental zero pruning hides a wrong term).
ALPHAS = (np.pi / 2, -0.6, 0.0, 1.1, np.pi / 2)


def _chain_links(count: int) -> list[DHLink]:
    rng = np.random.default_rng(5)
    return [_random_link(rng, alpha) for alpha in ALPHAS[:count]]


def _four_bar_coupling(count: int) -> np.ndarray:
    # theta_last = -theta_(last - 1): the parallelogram four-bar of the project.
    g = np.zeros((count, count - 1))
    g[: count - 1, : count - 1] = np.eye(count - 1)
    g[count - 1, count - 2] = -1.0
    return g


@pytest.fixture(
    scope="module",
    params=[pytest.param(5, marks=pytest.mark.slow, id="5-link"), pytest.param(3, id="3-link")],
)
def links(request) -> int:
    return request.param


@pytest.fixture(scope="module")
def chain(links):
    return lagrange_model(_chain_links(links), _four_bar_coupling(links), gravity=9.81)


@pytest.fixture(scope="module")
def chain_uncoupled(links):
    return lagrange_model(_chain_links(links), np.eye(links), gravity=9.81)


def _states(n_q: int, count: int = 8, seed: int = 6):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, size=n_q), rng.uniform(-2.0, 2.0, size=n_q)


def test_mass_matrix_symmetric_positive_definite(chain) -> None:
    for q, _ in _states(chain.n_q):
        mass = chain.mass_matrix(q)
        np.testing.assert_array_equal(mass, mass.T)
        assert np.linalg.eigvalsh(mass).min() > 0.0


def test_mdot_minus_2c_is_skew(chain) -> None:
    for q, v in _states(chain.n_q):
        mdot = (chain.mass_matrix(q + H * v) - chain.mass_matrix(q - H * v)) / (2 * H)
        n = mdot - 2.0 * chain.coriolis_matrix(q, v)
        np.testing.assert_allclose(n + n.T, 0.0, atol=FD_ATOL)


def test_gravity_is_gradient_of_potential(chain) -> None:
    for q, _ in _states(chain.n_q):
        fd = np.array(
            [
                (chain.potential_energy(q + H * e) - chain.potential_energy(q - H * e)) / (2 * H)
                for e in np.eye(chain.n_q)
            ]
        )
        np.testing.assert_allclose(chain.gravity(q), fd, atol=FD_ATOL)


def test_kinetic_energy_link_sum_equals_quadratic_form(chain) -> None:
    # kinetic_energy() sums link by link with world-frame angular Jacobians;
    # M is built from body-frame ones, so this cross-checks the two routes.
    for q, v in _states(chain.n_q):
        quad = 0.5 * v @ chain.mass_matrix(q) @ v
        np.testing.assert_allclose(chain.kinetic_energy(q, v), quad, rtol=EXACT_RTOL)


def test_coriolis_satisfies_lagrange_equations(chain) -> None:
    # With qddot = 0, d/dt(dT/dv) - dT/dq = Mdot v - dT/dq must equal C v.
    for q, v in _states(chain.n_q):
        mdot = (chain.mass_matrix(q + H * v) - chain.mass_matrix(q - H * v)) / (2 * H)
        dt_dq = np.array(
            [
                (chain.kinetic_energy(q + H * e, v) - chain.kinetic_energy(q - H * e, v)) / (2 * H)
                for e in np.eye(chain.n_q)
            ]
        )
        np.testing.assert_allclose(chain.coriolis_matrix(q, v) @ v, mdot @ v - dt_dq, atol=FD_ATOL)


def test_invariance_about_vertical_base_axis(chain) -> None:
    # Turning the whole chain about the vertical z0 changes neither its
    # inertia nor any height: M and C do not depend on q0 and g_0 = 0.
    for q, v in _states(chain.n_q):
        shifted = q.copy()
        shifted[0] += 0.9
        np.testing.assert_allclose(
            chain.mass_matrix(shifted), chain.mass_matrix(q), rtol=EXACT_RTOL, atol=EXACT_ATOL
        )
        np.testing.assert_allclose(
            chain.coriolis_matrix(shifted, v),
            chain.coriolis_matrix(q, v),
            rtol=1e-10,
            atol=1e-10,
        )
        assert abs(chain.gravity(q)[0]) < EXACT_ATOL


def test_coupling_is_a_congruence(chain, chain_uncoupled) -> None:
    # For theta = G q with constant G: M_q = G^T M_theta G, g_q = G^T g_theta
    # and, because Christoffel symbols transform as a tensor under a linear
    # change of coordinates, C_q(q, v) = G^T C_theta(G q, G v) G.
    g = chain.coupling
    for q, v in _states(chain.n_q):
        th, om = g @ q, g @ v
        np.testing.assert_allclose(
            chain.mass_matrix(q),
            g.T @ chain_uncoupled.mass_matrix(th) @ g,
            rtol=EXACT_RTOL,
            atol=EXACT_ATOL,
        )
        np.testing.assert_allclose(
            chain.coriolis_matrix(q, v),
            g.T @ chain_uncoupled.coriolis_matrix(th, om) @ g,
            rtol=1e-10,
            atol=1e-10,
        )
        np.testing.assert_allclose(
            chain.gravity(q), g.T @ chain_uncoupled.gravity(th), rtol=1e-12, atol=1e-11
        )


def test_frames_are_rigid_transforms(chain) -> None:
    for q, _ in _states(chain.n_q, count=3):
        frames = chain.frame_transforms(q)
        assert len(frames) == chain.n_links
        for t in frames:
            np.testing.assert_allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=EXACT_ATOL)
            assert np.linalg.det(t[:3, :3]) == pytest.approx(1.0, abs=EXACT_ATOL)
            np.testing.assert_array_equal(t[3], [0.0, 0.0, 0.0, 1.0])


# ---------------------------------------------------------------------------
# input handling
# ---------------------------------------------------------------------------


def test_all_exact_parameters_and_zero_gravity() -> None:
    # Every value is an exact integer, so the lambdified functions receive an
    # empty parameter tuple; this path must still work.
    eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    links = [DHLink(d=0.0, a=1.0, alpha=0.0, mass=1.0, inertia=eye, com=(0.0, 0.0, 0.0))]
    model = lagrange_model(links, np.eye(1), gravity=0.0)
    np.testing.assert_allclose(model.mass_matrix([0.3]), [[2.0]], rtol=EXACT_RTOL)
    np.testing.assert_allclose(model.gravity([0.3]), [0.0])
    assert model.potential_energy([0.3]) == 0.0


def test_rejects_bad_input() -> None:
    zero3 = ((0.0, 0.0, 0.0),) * 3
    link = DHLink(d=0.0, a=0.1, alpha=0.0, mass=1.0, inertia=zero3, com=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="coupling"):
        lagrange_model([link, link], np.eye(1))
    skew = ((1.0, 0.5, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="symmetric"):
        lagrange_model([DHLink(0.0, 0.1, 0.0, 1.0, skew, (0.0, 0.0, 0.0))], np.eye(1))
    model = lagrange_model([link], np.eye(1))
    with pytest.raises(ValueError, match="shape"):
        model.mass_matrix(np.zeros(2))
