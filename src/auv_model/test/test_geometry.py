"""The LAUV as viewers draw it: parts to scale, a URDF that says the same."""
import math
import xml.dom.minidom

import numpy as np

from auv_model.geometry import LAUV, Q_Z_TO_X, part_frames, part_poses_ned, parts, urdf
from auv_model.lauv import quat_multiply, rotation_matrices


def test_parts_span_the_hull_from_tail_to_nose_tip():
    by_name = {p.name: p for p in parts()}
    hull, nose = by_name['hull'], by_name['nose']
    axis = rotation_matrices(hull.q_body)[0] @ [0, 0, 1]          # a cylinder's axis is its z
    np.testing.assert_allclose(axis, [1, 0, 0], atol=1e-12)
    tail_x = hull.offset_body[0] - 0.5 * hull.size[2]
    nose_tip_x = nose.offset_body[0] + 0.5 * nose.size[0]
    assert math.isclose(nose_tip_x - tail_x, LAUV.length_m)
    assert math.isclose(tail_x, -0.5 * LAUV.length_m)
    assert hull.size[0] == hull.size[1] == LAUV.diameter_m
    # The fins reach the span beyond the hull on both sides, rudders vertical, planes horizontal.
    assert math.isclose(by_name['rudders'].size[2], LAUV.diameter_m + 2 * LAUV.fin_span_m)
    assert math.isclose(by_name['stern_planes'].size[1], LAUV.diameter_m + 2 * LAUV.fin_span_m)
    assert by_name['rudders'].offset_body[0] < tail_x + LAUV.fin_chord_m + 0.05


def test_urdf_has_the_parts_and_the_flu_link():
    doc = xml.dom.minidom.parseString(urdf()).documentElement
    assert doc.getAttribute('name') == 'lauv'
    links = {link.getAttribute('name'): link for link in doc.getElementsByTagName('link')}
    assert set(links) == {'base_link_frd', 'base_link'}
    visuals = links['base_link_frd'].getElementsByTagName('visual')
    assert [v.getAttribute('name') for v in visuals] == [p.name for p in parts()]
    hull = visuals[0]
    rpy = [float(a) for a in hull.getElementsByTagName('origin')[0].getAttribute('rpy').split()]
    np.testing.assert_allclose(rpy, [0.0, math.pi / 2, 0.0], atol=1e-9)   # Q_Z_TO_X as URDF rpy
    assert np.allclose(Q_Z_TO_X, [math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0])
    (joint,) = doc.getElementsByTagName('joint')
    assert joint.getElementsByTagName('parent')[0].getAttribute('link') == 'base_link_frd'
    roll = float(joint.getElementsByTagName('origin')[0].getAttribute('rpy').split()[0])
    assert math.isclose(roll, math.pi, rel_tol=1e-9)


def test_part_poses_are_each_part_moved_with_its_vehicle():
    rng = np.random.default_rng(3)
    vehicle_parts = parts()
    eta = rng.normal(size=(5, 3)) * 20.0
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    positions, q_parts = part_poses_ned(part_frames(vehicle_parts), eta, q)
    assert positions.shape == (len(vehicle_parts) * 5, 3) and q_parts.shape == (len(vehicle_parts) * 5, 4)
    for k, part in enumerate(vehicle_parts):
        for i in range(5):
            R = rotation_matrices(q[i])[0]
            np.testing.assert_allclose(positions[5 * k + i], eta[i] + R @ part.offset_body, atol=1e-12)
            # the part's frame in the world is the body's, then the part's own rotation
            np.testing.assert_allclose(rotation_matrices(q_parts[5 * k + i])[0],
                                       R @ rotation_matrices(part.q_body)[0], atol=1e-12)
            np.testing.assert_allclose(q_parts[5 * k + i], quat_multiply(q[i], part.q_body)[0], atol=1e-15)
