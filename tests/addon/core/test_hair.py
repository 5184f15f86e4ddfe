"""core.hair: co_hair blocks to strands, the Cycles radius profile, zero-length strands."""
import unittest

import numpy as np

from hair_shadow.core import hair


def block(strands):
    """Flat (n * P, 3) co_hair output from a list of per-strand point lists (padded with zeros)."""
    per = max(len(s) for s in strands)
    out = np.zeros((len(strands), per, 3), np.float32)
    for i, s in enumerate(strands):
        out[i, :len(s)] = s
    return out.reshape(-1, 3), per


class StrandsFromBlocksTest(unittest.TestCase):
    def test_all_zero_strands_dropped_and_tails_cut(self):
        a = [(1, 0, 0), (1, 0, 1), (1, 0, 2), (1, 0, 3)]
        b = [(0, 0, 0)] * 4                      # hidden by display_percentage
        c = [(2, 0, 0), (2, 0, 1)]               # a short path: zero tail
        d = [(0, 0, 0), (3, 0, 1), (3, 0, 2)]   # a root exactly at the origin is kept
        flat, per = block([a, b, c, d])
        points, offsets = hair.strands_from_blocks(flat, per)
        self.assertEqual(offsets.tolist(), [0, 4, 6, 9])
        np.testing.assert_array_equal(points[4:6], np.array(c, np.float32))
        np.testing.assert_array_equal(points[6:], np.array(d, np.float32))
        self.assertEqual(points.dtype, np.float32)
        self.assertEqual(offsets.dtype, np.uint32)

    def test_single_point_strands_dropped(self):
        flat, per = block([[(1, 1, 1)], [(1, 2, 3), (2, 3, 4)]])
        points, offsets = hair.strands_from_blocks(flat, per)
        self.assertEqual(offsets.tolist(), [0, 2])

    def test_empty(self):
        points, offsets = hair.strands_from_blocks(np.zeros((0, 3), np.float32), 5)
        self.assertEqual(points.shape, (0, 3))
        self.assertEqual(offsets.tolist(), [0])


class RadiusTest(unittest.TestCase):
    def reference(self, strand, root, tip, shape, scale, close_tip):
        """Cycles' shaperadius over the arc-length time, point by point (curves.cpp)."""
        seg = [0.0] + [float(np.linalg.norm(np.subtract(strand[i], strand[i - 1]))) for i in range(1, len(strand))]
        total, along, out = sum(seg), 0.0, []
        for i, s in enumerate(seg):
            along += s
            t = along / total if total > 0 else 0.0
            r = 1.0 - t
            if shape < 0:
                r = r ** (1.0 + shape)
            elif shape > 0:
                r = r ** (1.0 / (1.0 - shape))
            radius = r * (0.5 * scale * root - 0.5 * scale * tip) + 0.5 * scale * tip
            out.append(0.0 if close_tip and i == len(strand) - 1 else radius)
        return out

    def test_profile_matches_cycles(self):
        rng = np.random.default_rng(3)
        strands = [np.cumsum(rng.normal(size=(n, 3)), axis=0).astype(np.float32) for n in (2, 5, 9, 17)]
        points = np.concatenate(strands)
        offsets = np.concatenate([[0], np.cumsum([len(s) for s in strands])]).astype(np.uint32)
        for shape in (-0.6, 0.0, 0.5):
            for close_tip in (False, True):
                got = hair.particle_radius(points, offsets, 1.5, 0.2, shape, 0.01, close_tip, scale=2.0)
                expected = np.concatenate([self.reference(s, 1.5, 0.2, shape, 0.02, close_tip) for s in strands])
                np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-9)

    def test_arc_length_time(self):
        points = np.array([[0, 0, 0], [0, 0, 1], [0, 0, 3], [5, 5, 5], [5, 5, 5]], np.float32)
        offsets = np.array([0, 3, 5], np.uint32)
        np.testing.assert_allclose(hair.arc_length_time(points, offsets), [0, 1 / 3, 1, 0, 0], atol=1e-6)


class ZeroLengthTest(unittest.TestCase):
    def test_drop_zero_length(self):
        points = np.array([[0, 0, 0], [0, 0, 1], [2, 2, 2], [2, 2, 2], [3, 3, 3], [4, 3, 3]], np.float32)
        offsets = np.array([0, 2, 4, 6], np.uint32)
        radius = np.arange(6, dtype=np.float32)
        p, o, r = hair.drop_zero_length(points, offsets, radius)
        self.assertEqual(o.tolist(), [0, 2, 4])
        np.testing.assert_array_equal(r, [0, 1, 4, 5])
        np.testing.assert_array_equal(p[2:], points[4:])

    def test_uniform_scale(self):
        m = np.diag([2.0, 2.0, 2.0, 1.0])
        self.assertAlmostEqual(hair.uniform_scale(m), 2.0)
        m[:3, 3] = (5, 6, 7)
        self.assertAlmostEqual(hair.uniform_scale(m), 2.0)

    def test_check_csr(self):
        with self.assertRaises(ValueError):
            hair.check_csr(np.zeros((4, 3)), np.array([0, 3, 2, 4]))
        with self.assertRaises(ValueError):
            hair.check_csr(np.zeros((4, 3)), np.array([0, 3]))
        hair.check_csr(np.zeros((4, 3)), np.array([0, 1, 4]))
