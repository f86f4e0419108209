#include <arcfilter/evaluation/evaluation.h>

#include <cmath>
#include <map>

#include <gtest/gtest.h>

using arcfilter::Confusion;
using arcfilter::PointXYZIL;
using Cloud = pcl::PointCloud<PointXYZIL>;

namespace
{
  const std::uint32_t R = arcfilter::LABEL_REAL, A = arcfilter::LABEL_ARC;
}

TEST (Confusion, RatiosByHand)
{
  Confusion c;
  c.tp = 3; c.fn = 1; c.fp = 2; c.tn = 94;
  EXPECT_DOUBLE_EQ (c.accuracy (), 0.97);
  EXPECT_DOUBLE_EQ (c.precision (), 0.6);
  EXPECT_DOUBLE_EQ (c.recall (), 0.75);
  EXPECT_DOUBLE_EQ (c.f1 (), 2 * 0.6 * 0.75 / 1.35);
  EXPECT_EQ (Confusion ().f1 (), 0.0);
  EXPECT_NE (c.toJson ().find ("\"precision\": 60.0000"), std::string::npos);
}

TEST (SequenceEvaluator, EveryCellKnown)
{
  // Voxels at 1 m: A (0,0,0) real, B (1,0,0) real, C (5,0,0) arc, D (7,0,0) arc,
  // E (9,0,0) real + arc (a real voxel), F (11,0,0) arc in scan 1 and real in scan 2 (real).
  Cloud raw1, kept1, raw2, kept2;
  raw1.push_back ({0.2f, 0.5f, 0.5f, 0.f, R});  // A
  raw1.push_back ({0.7f, 0.5f, 0.5f, 0.f, R});  // A
  raw1.push_back ({1.5f, 0.5f, 0.5f, 0.f, R});  // B
  raw1.push_back ({5.5f, 0.5f, 0.5f, 0.f, A});  // C
  raw1.push_back ({7.5f, 0.5f, 0.5f, 0.f, A});  // D
  raw1.push_back ({9.2f, 0.5f, 0.5f, 0.f, R});  // E
  raw1.push_back ({9.8f, 0.5f, 0.5f, 0.f, A});  // E
  raw1.push_back ({11.5f, 0.5f, 0.5f, 0.f, A}); // F
  kept1.push_back (raw1[0]);                    // A kept (one of two)
  kept1.push_back (raw1[3]);                    // C's arc kept
  kept1.push_back (raw1[6]);                    // E: only its arc point kept
  raw2.push_back ({11.6f, 0.5f, 0.5f, 0.f, R}); // F
  raw2.push_back ({-0.5f, 0.5f, 0.5f, 0.f, A}); // G (-1,0,0) arc, removed
  // kept2 empty: everything in scan 2 removed.

  arcfilter::SequenceEvaluator ev (1.0);
  ev.addScan (raw1, kept1);
  ev.addScan (raw2, kept2);
  EXPECT_EQ (ev.arcVoxels (), 3u);   // C, D, G
  EXPECT_EQ (ev.realVoxels (), 4u);  // A, B, E, F
  EXPECT_EQ (ev.unmatchedKept (), 0u);

  const auto v = ev.voxelLevel ();
  EXPECT_EQ (v.tp, 2u);  // D, G absent
  EXPECT_EQ (v.fn, 1u);  // C present
  EXPECT_EQ (v.fp, 2u);  // B, F absent
  EXPECT_EQ (v.tn, 2u);  // A, E present

  const auto &p = ev.pointLevel ();
  EXPECT_EQ (p.tp, 3u);  // arcs removed: D, F (scan 1), G
  EXPECT_EQ (p.fn, 2u);  // C, E's arc
  EXPECT_EQ (p.fp, 4u);  // real removed: A's second, B, E's real, F(scan2)
  EXPECT_EQ (p.tn, 1u);  // A's first

  // From a map: A and C occupied, B free, nothing else known.
  octomap::OcTree map (1.0);
  map.updateNode (0.5, 0.5, 0.5, true);
  map.updateNode (5.5, 0.5, 0.5, true);
  map.updateNode (1.5, 0.5, 0.5, false);
  const auto m = ev.voxelLevel (map);
  EXPECT_EQ (m.tp, 2u);  // D, G
  EXPECT_EQ (m.fn, 1u);  // C
  EXPECT_EQ (m.fp, 3u);  // B, E, F
  EXPECT_EQ (m.tn, 1u);  // A
  EXPECT_THROW (ev.voxelLevel (octomap::OcTree (0.5)), std::invalid_argument);

  // The wrongly decided voxels: B and F lost (FP), C kept (FN). Sensor at the origin (default).
  const auto errors = ev.voxelErrors ();
  ASSERT_EQ (errors.size (), 3u);
  std::map<int, arcfilter::SequenceEvaluator::VoxelError> by_x;
  for (const auto &e : errors)
    by_x.emplace (static_cast<int> (std::floor (e.x)), e);
  ASSERT_EQ (by_x.count (1) + by_x.count (5) + by_x.count (11), 3u);
  const auto &b = by_x.at (1), &c = by_x.at (5), &f = by_x.at (11);
  EXPECT_TRUE (b.real);
  EXPECT_FALSE (c.real);
  EXPECT_TRUE (f.real);
  EXPECT_DOUBLE_EQ (b.x, 1.5);
  EXPECT_DOUBLE_EQ (b.y, 0.5);
  EXPECT_DOUBLE_EQ (b.z, 0.5);
  EXPECT_EQ (b.scans, 1u);
  EXPECT_EQ (b.points, 1u);
  EXPECT_NEAR (b.min_range, std::sqrt (1.5 * 1.5 + 0.5), 1e-5);
  // F: its arc point of scan 1 does not count once a real point arrives in scan 2.
  EXPECT_EQ (f.scans, 1u);
  EXPECT_EQ (f.points, 1u);
  EXPECT_EQ (f.first_scan, 1u);
  EXPECT_EQ (f.last_scan, 1u);
  EXPECT_NEAR (f.max_range, std::sqrt (11.6 * 11.6 + 0.5), 1e-4);
  EXPECT_EQ (c.scans, 1u);
  EXPECT_EQ (c.first_scan, 0u);
}

TEST (SequenceEvaluator, DuplicatesAndForeignPoints)
{
  Cloud raw, kept;
  raw.push_back ({1.f, 1.f, 1.f, 0.f, A});
  raw.push_back ({1.f, 1.f, 1.f, 0.f, A});  // an exact duplicate
  kept.push_back (raw[0]);                  // one of the two kept
  kept.push_back ({3.f, 3.f, 3.f, 0.f, R}); // not in the raw scan
  arcfilter::SequenceEvaluator ev (1.0);
  ev.addScan (raw, kept);
  EXPECT_EQ (ev.pointLevel ().fn, 1u);
  EXPECT_EQ (ev.pointLevel ().tp, 1u);
  EXPECT_EQ (ev.unmatchedKept (), 1u);
  EXPECT_EQ (ev.voxelLevel ().fn, 1u);  // the voxel is present through the kept copy
}
