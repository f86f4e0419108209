// pcd_inject_arcs: inject the simulator's transient arc particles (ArcModel, Table I) into a real
// PCD sequence, with a per-point label (0 = original point, 1 = injected particle).
#include <arcfilter/point_types.h>
#include <arcfilter/io/output_folder.h>
#include <arcfilter/io/output_guard.h>
#include <arcfilter/io/pcd_sequence_writer.h>
#include <arcfilter/io/sequence_reader.h>
#include <arcfilter/simulation/arc_model.h>
#include <arcfilter/simulation/intensity_model.h>
#include <arcfilter/version.h>

#include <CLI/CLI.hpp>

#include "cli.h"
#include <Eigen/Geometry>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace
{
  struct SlotInfo
  {
    Eigen::Isometry3d sensor_to_world = Eigen::Isometry3d::Identity ();
    Eigen::Vector3d origin = Eigen::Vector3d::Zero ();
    double ground_z = -std::numeric_limits<double>::infinity ();  ///< world z of the local ground
  };

  /** The VIEWPOINT line of a PCD file's header, verbatim (empty when absent). */
  std::string
  viewpointLine (const std::filesystem::path &file)
  {
    std::ifstream in (file, std::ios::binary);
    std::string line;
    while (std::getline (in, line))
    {
      if (line.rfind ("VIEWPOINT", 0) == 0)
        return line;
      if (line.rfind ("DATA", 0) == 0)
        break;
    }
    return std::string ();
  }

  /** Replace the VIEWPOINT line of the PCD header of \a file by \a viewpoint (PCL prints it with 6
    * significant digits; the original pose must survive bit for bit as text). */
  void
  restoreViewpoint (const std::filesystem::path &file, const std::string &viewpoint)
  {
    if (viewpoint.empty ())
      return;
    std::string bytes;
    {
      std::ifstream in (file, std::ios::binary);
      bytes.assign (std::istreambuf_iterator<char> (in), std::istreambuf_iterator<char> ());
    }
    const std::size_t data = bytes.find ("\nDATA ");
    const std::size_t vp = bytes.find ("\nVIEWPOINT ");
    if (data == std::string::npos || vp == std::string::npos || vp > data)
      throw arcfilter::InputError (file, "cannot find the VIEWPOINT line of the written header");
    const std::size_t end = bytes.find ('\n', vp + 1);
    bytes.replace (vp + 1, end - (vp + 1), viewpoint);
    std::ofstream out (file, std::ios::binary | std::ios::trunc);
    out.write (bytes.data (), static_cast<std::streamsize> (bytes.size ()));
    if (!out)
      throw arcfilter::InputError (file, "cannot write");
  }

  /** Low percentile of the world z of the finite points within \a radius of the sensor (ground level). */
  double
  groundLevel (const pcl::PointCloud<arcfilter::PointXYZIL> &world, const Eigen::Vector3d &origin, double radius)
  {
    std::vector<float> z;
    for (const auto &p : world.points)
    {
      if (!std::isfinite (p.x) || !std::isfinite (p.y) || !std::isfinite (p.z))
        continue;
      const double dx = p.x - origin.x (), dy = p.y - origin.y ();
      if (dx * dx + dy * dy <= radius * radius)
        z.push_back (p.z);
    }
    if (z.empty ())
      return origin.z () - 2.0;
    const std::size_t k = z.size () / 20;  // 5th percentile
    std::nth_element (z.begin (), z.begin () + k, z.end ());
    return z[k];
  }
}

int
main (int argc, char **argv)
{
  std::string input, output_dir;
  std::uint64_t seed = 1;
  double rate = 20.0, height = 10.0, min_range = 2.0, max_range = 60.0, clearance = 0.5;
  std::vector<double> contact;
  bool quiet = false, overwrite = false;

  CLI::App app{"Inject transient electric-arc particles into a real PCD sequence.\n"
               "Particles follow the simulator's ArcModel (Sec. III-B, Table I: per-axis spreads 13.77,\n"
               "12.29, 8.81 m around a contact point, truncated at 39.71 m; lifetime 1-4 scans; bursts\n"
               "in 0.5 s windows), are drawn in the world frame (the VIEWPOINT poses) and kept only where\n"
               "the sensor could see them at birth (range, above the local ground). Writes the same file\n"
               "names with fields x y z [intensity] label (0 = original point, 1 = injected particle),\n"
               "points in the sensor frame, the original VIEWPOINT. Every scan is a slot where arcing is\n"
               "possible; the result is a pure function of the input and the options.",
               "pcd_inject_arcs"};
  app.set_version_flag ("--version", std::string ("pcd_inject_arcs (arcfilter) ") + ARCFILTER_VERSION);
  app.add_option ("--input", input, "Input sequence: PCD directory, PCD file or list file")->required ();
  app.add_option ("--output-dir", output_dir, "Output directory (created; a folder that holds files is refused)")->required ();
  app.add_flag ("--overwrite", overwrite, "Replace the files of a previous run in --output-dir (as its manifest names them)");
  app.add_option ("--seed", seed, "Seed of the arc model")->capture_default_str ();
  app.add_option ("--rate", rate, "Arc particles per second (the model's default for a drone is 0.6)")
      ->check (arcfilter_apps::NonNegative ())->capture_default_str ();
  app.add_option ("--contact", contact, "World contact point X Y Z, m (default: above the middle of the sensor path)")
      ->expected (3);
  app.add_option ("--height", height, "Default contact point: this far above the middle sensor pose, m")
      ->capture_default_str ();
  app.add_option ("--min-range", min_range, "Accept particles at least this far from the sensor, m")
      ->check (arcfilter_apps::NonNegative ())->capture_default_str ();
  app.add_option ("--max-range", max_range, "Accept particles at most this far from the sensor, m")
      ->check (arcfilter_apps::Positive ())->capture_default_str ();
  app.add_option ("--clearance", clearance, "Accept particles at least this far above the local ground, m")
      ->capture_default_str ();
  app.add_flag ("-q,--quiet", quiet, "Print nothing on success");
  ARCFILTER_PARSE (app, argc, argv);

  try
  {
    if (min_range >= max_range)
      throw std::invalid_argument ("--min-range must be below --max-range");
    const auto files = arcfilter::SequenceReader::listInputs ({input});
    const std::filesystem::path out_dir (output_dir);
    {
      arcfilter::OutputGuard guard;
      guard.addInputs (files);
      guard.addInputArgument (input);
      guard.addOutputDir (out_dir, "--output-dir", files);
      guard.check ();
    }
    std::vector<std::filesystem::path> names;
    for (const auto &f : files)
      names.push_back (f.filename ());
    arcfilter::OutputFolder folder (out_dir, "--output-dir", "pcd_inject_arcs", overwrite, names, files);

    // Pass 1: poses and ground levels of every slot (the acceptance of a particle born in slot s
    // needs the sensor pose of scan s).
    std::vector<SlotInfo> slots;
    slots.reserve (files.size ());
    {
      arcfilter::SequenceReader reader (files);
      arcfilter::Scan scan;
      pcl::PointCloud<arcfilter::PointXYZIL> world;
      while (reader.next (scan))
      {
        SlotInfo s;
        s.sensor_to_world = scan.pose.transform ();
        s.origin = s.sensor_to_world.translation ();
        arcfilter::toWorldFrame (scan, false, world);
        s.ground_z = groundLevel (world, s.origin, 20.0);
        slots.push_back (s);
      }
    }
    Eigen::Vector3d contact_point;
    if (contact.size () == 3)
      contact_point = Eigen::Vector3d (contact[0], contact[1], contact[2]);
    else
      contact_point = slots[slots.size () / 2].origin + Eigen::Vector3d (0.0, 0.0, height);

    arcfilter::simulation::ArcModel::Parameters params;
    params.rate = rate;
    const arcfilter::simulation::ArcModel model (params, seed);
    const auto emission = [&] (int slot) {
      arcfilter::simulation::ArcEmission e;
      e.active = slot >= 0 && slot < static_cast<int> (slots.size ());
      e.point = contact_point;
      return e;
    };
    const auto accept = [&] (int slot, const Eigen::Vector3d &p) {
      if (slot < 0 || slot >= static_cast<int> (slots.size ()))
        return false;
      const SlotInfo &s = slots[slot];
      const double range = (p - s.origin).norm ();
      return range >= min_range && range <= max_range && p.z () >= s.ground_z + clearance;
    };
    const arcfilter::simulation::IntensityModel intensity_model;

    arcfilter::SequenceReader reader (files);
    arcfilter::Scan scan;
    std::size_t original = 0, injected = 0;
    while (reader.next (scan))
    {
      const int k = static_cast<int> (scan.index);
      const Eigen::Isometry3d world_to_sensor = scan.pose.transform ().inverse ();
      std::mt19937_64 noise (seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t> (k));
      std::normal_distribution<double> range_noise (0.0, 0.02);

      std::vector<Eigen::Vector3f> particles;
      std::vector<float> particle_intensity;
      for (const auto &a : model.aliveAt (k, emission, accept))
      {
        Eigen::Vector3d ps = world_to_sensor * model.positionAt (a, k);
        const double range = ps.norm ();
        if (range > 1e-6)
          ps *= (range + range_noise (noise)) / range;
        particles.push_back (ps.cast<float> ());
        particle_intensity.push_back (intensity_model.intensity (
            arcfilter::simulation::IntensityModel::power (a.reflectance, a.cos_incidence, range)));
      }

      const std::filesystem::path out_file = out_dir / scan.path.filename ();
      const Eigen::Vector4f origin (static_cast<float> (scan.pose.t.x ()), static_cast<float> (scan.pose.t.y ()),
                                    static_cast<float> (scan.pose.t.z ()), 0.f);
      const Eigen::Quaternionf orientation = scan.pose.q.cast<float> ();
      int rc = 0;
      if (scan.has_intensity)
      {
        pcl::PointCloud<arcfilter::PointXYZIL> cloud;
        cloud.reserve (scan.points->size () + particles.size ());
        for (const auto &p : scan.points->points)
          cloud.push_back (arcfilter::PointXYZIL (p.x, p.y, p.z, p.intensity, arcfilter::LABEL_REAL));
        for (std::size_t i = 0; i < particles.size (); ++i)
          cloud.push_back (arcfilter::PointXYZIL (particles[i].x (), particles[i].y (), particles[i].z (),
                                                  particle_intensity[i], arcfilter::LABEL_ARC));
        cloud.width = static_cast<std::uint32_t> (cloud.size ());
        cloud.height = 1;
        cloud.is_dense = scan.non_finite == 0;
        cloud.sensor_origin_ = origin;
        cloud.sensor_orientation_ = orientation;
        arcfilter::writePcdBinary (out_file.string (), cloud);
        rc = 0;
      }
      else
      {
        pcl::PointCloud<pcl::PointXYZL> cloud;
        cloud.reserve (scan.points->size () + particles.size ());
        for (const auto &p : scan.points->points)
        {
          pcl::PointXYZL q;
          q.x = p.x; q.y = p.y; q.z = p.z; q.label = arcfilter::LABEL_REAL;
          cloud.push_back (q);
        }
        for (const auto &ps : particles)
        {
          pcl::PointXYZL q;
          q.x = ps.x (); q.y = ps.y (); q.z = ps.z (); q.label = arcfilter::LABEL_ARC;
          cloud.push_back (q);
        }
        cloud.width = static_cast<std::uint32_t> (cloud.size ());
        cloud.height = 1;
        cloud.is_dense = scan.non_finite == 0;
        cloud.sensor_origin_ = origin;
        cloud.sensor_orientation_ = orientation;
        arcfilter::writePcdBinary (out_file.string (), cloud);
        rc = 0;
      }
      if (rc != 0)
        throw arcfilter::InputError (out_file, "cannot write");
      restoreViewpoint (out_file, viewpointLine (scan.path));
      original += scan.points->size ();
      injected += particles.size ();
    }
    folder.finish ("ok");
    if (!quiet)
      std::printf ("pcd_inject_arcs: %zu scans, %zu original points, %zu injected particle points, "
                   "contact point (%.2f, %.2f, %.2f)\n",
                   files.size (), original, injected, contact_point.x (), contact_point.y (), contact_point.z ());
  }
  catch (const std::exception &e)
  {
    std::fprintf (stderr, "pcd_inject_arcs: %s\n", arcfilter_apps::printable (e.what ()).c_str ());
    return 1;
  }
  return 0;
}
