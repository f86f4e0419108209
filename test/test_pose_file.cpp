#include <arcfilter/io/pose_file.h>

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

using arcfilter::parsePoses;
using arcfilter::PoseFormat;

TEST (PoseFile, KittiRows)
{
  // Identity, then a 90 deg yaw with a translation.
  const std::string text =
    "1 0 0 0 0 1 0 0 0 0 1 0\n"
    "# comment\n\n"
    "0 -1 0 1.5 1 0 0 -2 0 0 1 3\n";
  const auto poses = parsePoses (text, "k.txt");
  ASSERT_EQ (poses.size (), 2u);
  EXPECT_TRUE (poses[0].t.isZero ());
  EXPECT_NEAR (poses[0].q.angularDistance (Eigen::Quaterniond::Identity ()), 0.0, 1e-12);
  EXPECT_EQ (poses[1].t, Eigen::Vector3d (1.5, -2, 3));
  const Eigen::Vector3d x = poses[1].transform () * Eigen::Vector3d (1, 0, 0);
  EXPECT_NEAR ((x - Eigen::Vector3d (1.5, -1, 3)).norm (), 0.0, 1e-12);
  EXPECT_FALSE (poses[1].has_stamp);
}

TEST (PoseFile, TumRows)
{
  const double s = std::sqrt (0.5);
  const std::string text = "0.0 1 2 3 0 0 0 1\n0.1 4 5 6 0 0 " + std::to_string (s) + " " + std::to_string (s) + "\n";
  const auto poses = parsePoses (text, "t.txt");
  ASSERT_EQ (poses.size (), 2u);
  EXPECT_TRUE (poses[1].has_stamp);
  EXPECT_DOUBLE_EQ (poses[1].stamp, 0.1);
  const Eigen::Vector3d x = poses[1].transform () * Eigen::Vector3d (1, 0, 0);
  EXPECT_NEAR ((x - Eigen::Vector3d (4, 6, 6)).norm (), 0.0, 1e-5);
}

TEST (PoseFile, ClearErrors)
{
  auto message = [] (const std::string &text, PoseFormat f = PoseFormat::Auto) {
    try
    {
      parsePoses (text, "p.txt", f);
    }
    catch (const std::runtime_error &e)
    {
      return std::string (e.what ());
    }
    return std::string ();
  };
  EXPECT_EQ (message (""), "p.txt: no poses in the file");
  EXPECT_NE (message ("1 2 3\n").find ("p.txt:1: 3 columns"), std::string::npos);
  EXPECT_NE (message ("0 0 0 0 0 0 0 1\n0 0 0 0 0 0 1\n").find ("p.txt:2: 7 columns"), std::string::npos);
  EXPECT_NE (message ("0 0 0 0 0 0 0 x\n").find ("not a number"), std::string::npos);
  EXPECT_NE (message ("0 0 0 nan 0 0 0 1\n").find ("NaN"), std::string::npos);
  EXPECT_NE (message ("0 0 0 0 0 0 0 0\n").find ("quaternion norm"), std::string::npos);
  EXPECT_NE (message ("2 0 0 0 0 1 0 0 0 0 1 0\n").find ("determinant"), std::string::npos);
  EXPECT_NE (message ("0 0 0 0 0 0 0 1\n", PoseFormat::Kitti).find ("needs 12"), std::string::npos);
  // TUM stamps must increase: one pose per scan, in scan order.
  EXPECT_NE (message ("0.1 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n").find ("p.txt:2: stamp 0.100000 does not increase"),
             std::string::npos) << message ("0.1 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n");
  EXPECT_NE (message ("0.2 0 0 0 0 0 0 1\n0.3 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n").find ("p.txt:3: stamp"), std::string::npos);
  EXPECT_THROW (arcfilter::readPoseFile ("/nonexistent/poses.txt"), std::runtime_error);
}
