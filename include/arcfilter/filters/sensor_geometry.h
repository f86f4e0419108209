#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <pcl/point_cloud.h>

#include <arcfilter/point_types.h>

namespace arcfilter
{
  /** \brief How a scanning LiDAR sampled one scan, measured from its returns alone.
    *
    * A spinning sensor fires its lasers at fixed elevations about its spin axis and steps in
    * azimuth between firings: its returns lie on rings (cones about the axis), dA apart along a
    * ring and dE apart across rings. The estimate uses no ring field, no stored order and no model
    * table, so that it holds for any sensor, mount and file layout:
    *
    * - along-ring neighbours: of each sampled return's nearest neighbours in direction, the nearest
    *   that differs from it in azimuth alone;
    * - spin axis: the direction least spread among the chords to those neighbours (a chord along a
    *   ring is perpendicular to the axis), seeded by the least eigenvector of the second moment of
    *   the return directions (a sweep is a band about the axis), or, when few returns pass as
    *   along from that seed (a sweep seen over part of its turn), by the least-spread direction of
    *   the chords to the nearest returns;
    * - dA: the median azimuth step to the along-ring neighbour; a dropped return leaves the
    *   neighbour on the other side, so dropouts do not bias it;
    * - dE: the median elevation step from each sampled return to the nearest return above or below
    *   it (more across than along, beyond what the ring's own elevation jitter reaches).
    *
    * Returns of one laser at one elevation share that elevation only as seen from the laser: a
    * laser mounted a few centimetres off the axis (HDL-64E) shifts its ring's apparent elevation
    * with range. Neighbours on a surface are at about the same range, so the local steps measured
    * here are those the filter's neighbourhoods see.
    */
  struct SensorGeometry
  {
    bool measured = false;                          ///< false: too few returns
    /// "rings" (a spinning sensor: every field below is measured) or "no rings" (only the spacing)
    std::string pattern = "no rings";
    std::string why;                                ///< not measured, or no rings: why
    double spacing_deg = 0.0;                       ///< median angle between nearest returns, any pattern
    Eigen::Vector3d spin_axis = Eigen::Vector3d::UnitZ ();  ///< in the sensor frame, z >= 0
    double tilt_deg = 0.0;                          ///< angle between the spin axis and sensor z
    double azimuth_step_deg = 0.0;                  ///< dA
    double ring_spacing_deg = 0.0;                  ///< dE, the median
    double ring_spacing_p10_deg = 0.0, ring_spacing_p90_deg = 0.0;  ///< its spread (uneven ring tables)
    /// The ring gap by elevation, for uneven ring tables: (elevation about the spin axis, the
    /// median of the sampled returns' gaps to their nearest ring), deg, one entry per 0.5 deg of
    /// elevation that holds 8 samples or more, ascending.
    std::vector<std::pair<double, double> > ring_gaps_deg;
    /// How far the returns reach: the 99th percentile of their ranges, m (any pattern).
    double range_p99_m = 0.0;
    double along_ring_share = 0.0;                  ///< share of sampled returns with a neighbour along their ring
    /// Spread of the chords to those neighbours along the spin axis, relative to across it: near 0
    /// for rings, which lie in planes across the axis.
    double chord_flatness = 1.0;
    std::size_t returns = 0;                        ///< finite returns used
    std::size_t samples = 0;                        ///< returns whose neighbourhoods were measured
  };

  /** \brief The sampling geometry of \a scan, whose points are in the sensor frame (the sensor at
    * the origin). Deterministic; about 20-60 ms for 120k returns. With \a quick, only what tells
    * one sensor or spin rate from another (the pattern, the spacing, the spin axis and dA), from
    * a quarter of the samples: the check that a measured sampling still fits. */
  SensorGeometry measureSensorGeometry (const pcl::PointCloud<PointXYZIL> &scan, bool quick = false);
}
