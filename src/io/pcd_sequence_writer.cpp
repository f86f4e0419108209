#include <arcfilter/impl/grow.hpp>
#include <arcfilter/io/pcd_sequence_writer.h>
#include "io/field_types.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unistd.h>
#include <iterator>

namespace fs = std::filesystem;

namespace arcfilter
{
  namespace
  {
    // The fewest digits (up to 17) that read back as v: 512361.872 stays "512361.872".
    std::string
    shortest (double v)
    {
      char s[40];
      for (int digits = 9; digits <= 17; ++digits)
      {
        std::snprintf (s, sizeof s, "%.*g", digits, v);
        if (std::strtod (s, nullptr) == v)
          break;
      }
      return s;
    }

    void
    writeWithViewpoint (const std::string &path, const pcl::PCLPointCloud2 &cloud, const char *vp,
                        std::vector<char> *buffer, const pcl::Indices *points)
    {
      std::vector<const pcl::PCLPointField *> fields;
      std::size_t packed = 0;
      std::ostringstream h;
      h << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
      for (const auto &f : cloud.fields)
      {
        // toPCLPointCloud2 leaves no field for alignment padding, so packing drops the padding.
        fields.push_back (&f);
        h << ' ' << f.name;
      }
      auto typeChar = [] (std::uint8_t t) {
        switch (t)
        {
          case pcl::PCLPointField::INT8: case pcl::PCLPointField::INT16: case pcl::PCLPointField::INT32:
          case pcl::PCLPointField::INT64: return 'I';
          case pcl::PCLPointField::FLOAT32: case pcl::PCLPointField::FLOAT64: return 'F';
          default: return 'U';
        }
      };
      h << "\nSIZE";
      for (const auto *f : fields)
        h << ' ' << detail::typeSize (f->datatype);
      h << "\nTYPE";
      for (const auto *f : fields)
        h << ' ' << typeChar (f->datatype);
      // The fields as spans of bytes: fields that follow each other in the point are one span, so a
      // point read from a file (no padding) is a single span, and consecutive points one copy.
      struct Span
      {
        std::size_t offset, bytes;
      };
      std::vector<Span> spans;
      h << "\nCOUNT";
      for (const auto *f : fields)
      {
        h << ' ' << std::max<std::uint32_t> (f->count, 1);
        const std::size_t bytes = detail::typeSize (f->datatype) * std::max<std::uint32_t> (f->count, 1);
        packed += bytes;
        if (!spans.empty () && spans.back ().offset + spans.back ().bytes == f->offset)
          spans.back ().bytes += bytes;
        else
          spans.push_back ({f->offset, bytes});
      }
      const std::uint64_t total = static_cast<std::uint64_t> (cloud.width) * cloud.height;
      const std::uint64_t n = points ? points->size () : total;
      h << "\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT " << vp << "\nPOINTS " << n << "\nDATA binary\n";
      const bool whole = spans.size () == 1 && spans[0].offset == 0 && spans[0].bytes == cloud.point_step &&
                         (cloud.height <= 1 || cloud.row_step == static_cast<std::uint64_t> (cloud.width) * cloud.point_step);
      auto source = [&] (std::uint64_t i) {
        const std::uint64_t row = cloud.width ? i / cloud.width : 0, col = cloud.width ? i % cloud.width : 0;
        return cloud.data.data () + row * cloud.row_step + col * cloud.point_step;
      };
      std::vector<char> own;
      std::vector<char> &data = buffer ? *buffer : own;
      data.resize (static_cast<std::size_t> (n * packed));
      char *dst = data.data ();
      for (std::uint64_t j = 0; j < n;)
      {
        const std::uint64_t i = points ? static_cast<std::uint64_t> ((*points)[j]) : j;
        if ((points && (*points)[j] < 0) || i >= total)
          throw std::runtime_error (path + ": point index " + std::to_string ((points ? (*points)[j] : 0)) +
                                    " outside the cloud");
        if (whole)
        {
          std::uint64_t run = 1;  // points i, i + 1, ... written in a row
          while (j + run < n && (!points || static_cast<std::uint64_t> ((*points)[j + run]) == i + run) && i + run < total)
            ++run;
          std::memcpy (dst, source (i), static_cast<std::size_t> (run * packed));
          dst += run * packed;
          j += run;
          continue;
        }
        const std::uint8_t *src = source (i);
        for (const auto &sp : spans)
        {
          std::memcpy (dst, src + sp.offset, sp.bytes);
          dst += sp.bytes;
        }
        ++j;
      }
      std::ofstream out (path, std::ios::binary | std::ios::trunc);
      if (!out)
        throw std::runtime_error (path + ": cannot create file: " + std::strerror (errno));
      const std::string header = h.str ();
      out.write (header.data (), static_cast<std::streamsize> (header.size ()));
      out.write (data.data (), static_cast<std::streamsize> (data.size ()));
      out.flush ();
      if (!out.good ())
        throw std::runtime_error (path + ": cannot write (disk full?)");
    }
  }

  void
  writePcdBinary (const std::string &path, const pcl::PCLPointCloud2 &cloud, const Eigen::Vector4f &origin,
                  const Eigen::Quaternionf &orientation, std::vector<char> *buffer, const pcl::Indices *points)
  {
    char vp[256];
    std::snprintf (vp, sizeof vp, "%.9g %.9g %.9g %.9g %.9g %.9g %.9g", origin[0], origin[1], origin[2],
                   orientation.w (), orientation.x (), orientation.y (), orientation.z ());
    writeWithViewpoint (path, cloud, vp, buffer, points);
  }

  void
  writePcdBinary (const std::string &path, const pcl::PCLPointCloud2 &cloud, const Eigen::Vector3d &origin,
                  const Eigen::Quaterniond &orientation, std::vector<char> *buffer, const pcl::Indices *points)
  {
    const std::string vp = shortest (origin.x ()) + ' ' + shortest (origin.y ()) + ' ' + shortest (origin.z ()) + ' ' +
                           shortest (orientation.w ()) + ' ' + shortest (orientation.x ()) + ' ' +
                           shortest (orientation.y ()) + ' ' + shortest (orientation.z ());
    writeWithViewpoint (path, cloud, vp.c_str (), buffer, points);
  }


  PcdSequenceWriter::PcdSequenceWriter (const fs::path &output_dir)
    : dir_ (output_dir)
  {
    std::error_code ec;
    fs::create_directories (dir_, ec);
    if (ec || !fs::is_directory (dir_))
      throw InputError (dir_, "cannot create output directory" + (ec ? ": " + ec.message () : std::string (": a file is in the way")));
    const fs::path probe = dir_ / (".arcfilter-write-test-" + std::to_string (::getpid ()));
    {
      std::ofstream f (probe);
      if (!f || !(f << "x") || !(f.flush ()))
        throw InputError (dir_, "output directory is not writable");
    }
    fs::remove (probe, ec);
  }

  fs::path
  PcdSequenceWriter::write (const Scan &scan, const pcl::Indices &kept)
  {
    const fs::path target = dir_ / scan.path.filename ();
    const fs::path tmp = dir_ / ("." + scan.path.filename ().string () + ".tmp-" + std::to_string (::getpid ()));
    std::error_code ec;
    try
    {
      writePcdBinary (tmp.string (), *scan.blob, scan.viewpoint_origin, scan.viewpoint_orientation, &packed_, &kept);
    }
    catch (const std::runtime_error &)
    {
      fs::remove (tmp, ec);
      throw InputError (target, "cannot write filtered scan (disk full or not writable?)");
    }
    fs::rename (tmp, target, ec);
    if (ec)
    {
      fs::remove (tmp, ec);
      throw InputError (target, "cannot move filtered scan into place: " + ec.message ());
    }
    return target;
  }
}
