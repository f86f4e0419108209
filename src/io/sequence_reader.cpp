#include <arcfilter/impl/file_name.hpp>
#include <arcfilter/impl/grow.hpp>
#include <arcfilter/io/pcd_parser.h>
#include <arcfilter/io/sequence_reader.h>
#include "io/field_types.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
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
    bool isDigit (char c) { return std::isdigit (static_cast<unsigned char> (c)) != 0; }

    // Compares the numbers at a[i] and b[j] by value, a decimal fraction included (a '.' between
    // digits: "100.25" < "100.5"), and moves i and j past them. Returns <0, 0 or >0; on a tie in
    // value, *zeros tells which has fewer leading or trailing zeros (the shorter spelling first).
    int
    compareNumbers (const std::string &a, std::size_t &i, const std::string &b, std::size_t &j, int *zeros)
    {
      auto run = [] (const std::string &s, std::size_t k) {
        while (k < s.size () && isDigit (s[k]))
          ++k;
        return k;
      };
      const std::size_t ie = run (a, i), je = run (b, j);
      // Integers by value without overflow: strip leading zeros, then length, then digits.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js)
        return ie - is < je - js ? -1 : 1;
      if (const int c = a.compare (is, ie - is, b, js, je - js))
        return c;
      int spelling = static_cast<int> (ie - i) - static_cast<int> (je - j);
      i = ie;
      j = je;
      // Fractions digit by digit, a missing digit reading 0.
      const bool fa = i + 1 < a.size () && a[i] == '.' && isDigit (a[i + 1]);
      const bool fb = j + 1 < b.size () && b[j] == '.' && isDigit (b[j + 1]);
      if (fa || fb)
      {
        std::size_t ia = fa ? i + 1 : i, jb = fb ? j + 1 : j;
        const std::size_t ae = fa ? run (a, ia) : ia, be = fb ? run (b, jb) : jb;
        for (; ia < ae || jb < be; ++ia, ++jb)
        {
          const char ca = ia < ae ? a[ia] : '0', cb = jb < be ? b[jb] : '0';
          if (ca != cb)
            return ca < cb ? -1 : 1;
        }
        if (!spelling)
          spelling = static_cast<int> (ae - i) - static_cast<int> (be - j);
        i = ae;
        j = be;
      }
      if (zeros && !*zeros)
        *zeros = spelling;
      return 0;
    }
  }

  bool
  SequenceReader::naturalLess (const std::string &a, const std::string &b)
  {
    // Numbers by value, then the rest without case; what still ties is ordered by the spelling
    // of its numbers, then byte by byte, so that the order is the same on every machine.
    std::size_t i = 0, j = 0;
    int zeros = 0;
    while (i < a.size () && j < b.size ())
    {
      if (isDigit (a[i]) && isDigit (b[j]))
      {
        if (const int c = compareNumbers (a, i, b, j, &zeros))
          return c < 0;
        continue;
      }
      const int ca = std::tolower (static_cast<unsigned char> (a[i])), cb = std::tolower (static_cast<unsigned char> (b[j]));
      if (ca != cb)
        return ca < cb;
      ++i;
      ++j;
    }
    if (a.size () - i != b.size () - j)
      return a.size () - i < b.size () - j;
    if (zeros)
      return zeros < 0;
    return a < b;
  }

  namespace
  {
    bool
    isPcd (const fs::path &p)
    {
      return detail::lowerExtension (p) == ".pcd";
    }

    bool
    isListFile (const fs::path &p)
    {
      const std::string ext = detail::lowerExtension (p);
      return ext == ".txt" || ext == ".lst";
    }

    void
    requireReadable (const fs::path &p)
    {
      std::error_code ec;
      const auto st = fs::status (p, ec);
      if (ec && ec != std::errc::no_such_file_or_directory)
        throw InputError (p, ec.message ());
      if (ec || !fs::exists (st))
        throw InputError (p, "no such file or directory");
      if (::access (p.c_str (), R_OK) != 0)
        throw InputError (p, std::string ("cannot read: ") + std::strerror (errno));
    }

    void
    listDirectory (const fs::path &dir, std::vector<fs::path> &out)
    {
      std::vector<fs::path> found;
      std::error_code ec;
      fs::directory_iterator it (dir, ec), end;
      if (ec)
        throw InputError (dir, "cannot list directory: " + ec.message ());
      for (; it != end; it.increment (ec))
      {
        if (ec)
          throw InputError (dir, "cannot list directory: " + ec.message ());
        std::error_code ec2;
        // Hidden files are not scans: ".name.tmp-PID" is a write in progress, "._name.pcd" the
        // resource fork a Mac leaves on a USB stick.
        const bool hidden = it->path ().filename ().string ().rfind ('.', 0) == 0;
        if (!hidden && isPcd (it->path ()) && it->is_regular_file (ec2))
          found.push_back (it->path ());
      }
      if (found.empty ())
        throw InputError (dir, "directory has no .pcd files");
      std::sort (found.begin (), found.end (), [] (const fs::path &a, const fs::path &b) {
        return SequenceReader::naturalLess (a.filename ().string (), b.filename ().string ());
      });
      out.insert (out.end (), std::make_move_iterator (found.begin ()), std::make_move_iterator (found.end ()));
    }

    void
    listFromFile (const fs::path &list, std::vector<fs::path> &out)
    {
      requireReadable (list);
      std::ifstream f (list, std::ios::binary);
      if (!f)
        throw InputError (list, "cannot open list file");
      const std::string text ((std::istreambuf_iterator<char> (f)), std::istreambuf_iterator<char> ());
      std::vector<fs::path> files;
      try
      {
        files = SequenceReader::parseList (text, list.parent_path ());
      }
      catch (const InputError &e)  // parseList knows the folder, not the list
      {
        const std::string what = e.what (), prefix = e.file ().string () + ": ";
        throw InputError (list, what.rfind (prefix, 0) == 0 ? what.substr (prefix.size ()) : what);
      }
      if (files.empty ())
        throw InputError (list, "list file names no files");
      for (const auto &p : files)
        requireReadable (p);
      out.insert (out.end (), std::make_move_iterator (files.begin ()), std::make_move_iterator (files.end ()));
    }
  }

  std::vector<fs::path>
  SequenceReader::parseList (const std::string &text, const fs::path &base)
  {
    std::vector<fs::path> files;
    // A UTF-8 byte order mark (editors on Windows write one) is not part of the first path.
    std::size_t pos = text.compare (0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
    std::size_t number = 0;
    while (pos < text.size ())
    {
      ++number;
      std::size_t eol = text.find ('\n', pos);
      if (eol == std::string::npos)
        eol = text.size ();
      std::string line = text.substr (pos, eol - pos);
      pos = eol + 1;
      if (line.find ('\0') != std::string::npos)
        throw InputError (base, "line " + std::to_string (number) + " holds a NUL byte");
      const auto a = line.find_first_not_of (" \t\r");
      if (a == std::string::npos || line[a] == '#')
        continue;
      const auto b = line.find_last_not_of (" \t\r");
      fs::path p = line.substr (a, b - a + 1);
      files.push_back (p.is_relative () ? base / p : p);
    }
    return files;
  }

  std::vector<fs::path>
  SequenceReader::listInputs (const std::vector<std::string> &inputs)
  {
    std::vector<fs::path> files;
    for (const auto &in : inputs)
    {
      if (!in.empty () && in[0] == '@')
      {
        listFromFile (in.substr (1), files);
        continue;
      }
      const fs::path p (in);
      requireReadable (p);
      std::error_code ec;
      if (fs::is_directory (p, ec))
        listDirectory (p, files);
      else if (isListFile (p))
        listFromFile (p, files);
      else
        files.push_back (p);
    }
    if (files.empty ())
      throw InputError (fs::path ("(inputs)"), "no input files given");
    return files;
  }

  SequenceReader::SequenceReader (std::vector<fs::path> files, double scan_rate_hz)
    : files_ (std::move (files)), scan_rate_hz_ (scan_rate_hz)
  {
    if (!(scan_rate_hz_ > 0.0) || !std::isfinite (scan_rate_hz_))
      throw std::invalid_argument ("scan rate must be > 0 Hz");
  }

  void
  SequenceReader::setPoses (std::vector<Pose> poses)
  {
    if (!poses.empty () && poses.size () != files_.size ())
      throw std::invalid_argument ("the pose file has " + std::to_string (poses.size ()) +
                                   " poses for " + std::to_string (files_.size ()) + " scans");
    poses_ = std::move (poses);
  }

  bool
  SequenceReader::next (Scan &scan)
  {
    if (next_ >= files_.size ())
      return false;
    read (next_, scan, bytes_);
    ++next_;
    return true;
  }

  SequenceReader::SequenceReader (std::shared_ptr<const ScanSource> source, double scan_rate_hz)
    : SequenceReader (std::vector<fs::path> (), scan_rate_hz)
  {
    source_ = std::move (source);
    for (std::size_t i = 0; i < source_->size (); ++i)
      files_.push_back (source_->name (i));
  }

  void
  SequenceReader::read (std::size_t i, Scan &scan, std::string &buffer) const
  {
    if (source_)
    {
      source_->read (i, scan);
      scan.index = i;
      if (!poses_.empty ())
      {
        scan.pose = poses_[i];
        if (scan.pose.has_stamp)
          scan.stamp = scan.pose.stamp;
      }
      return;
    }
    readFile (files_.at (i), scan, buffer);
    scan.index = i;
    scan.stamp = static_cast<double> (i) / scan_rate_hz_;
    if (!poses_.empty ())
    {
      scan.pose = poses_[i];
      if (scan.pose.has_stamp)
        scan.stamp = scan.pose.stamp;
    }
  }

  namespace
  {
    double
    readValue (const std::uint8_t *p, std::uint8_t datatype)
    {
      switch (datatype)
      {
        case pcl::PCLPointField::INT8:    { std::int8_t v; std::memcpy (&v, p, 1); return v; }
        case pcl::PCLPointField::UINT8:   { std::uint8_t v; std::memcpy (&v, p, 1); return v; }
        case pcl::PCLPointField::INT16:   { std::int16_t v; std::memcpy (&v, p, 2); return v; }
        case pcl::PCLPointField::UINT16:  { std::uint16_t v; std::memcpy (&v, p, 2); return v; }
        case pcl::PCLPointField::INT32:   { std::int32_t v; std::memcpy (&v, p, 4); return v; }
        case pcl::PCLPointField::UINT32:  { std::uint32_t v; std::memcpy (&v, p, 4); return v; }
        case pcl::PCLPointField::FLOAT32: { float v; std::memcpy (&v, p, 4); return v; }
        case pcl::PCLPointField::INT64:   { std::int64_t v; std::memcpy (&v, p, 8); return static_cast<double> (v); }
        case pcl::PCLPointField::UINT64:  { std::uint64_t v; std::memcpy (&v, p, 8); return static_cast<double> (v); }
        case pcl::PCLPointField::FLOAT64: { double v; std::memcpy (&v, p, 8); return v; }
        default: return std::numeric_limits<double>::quiet_NaN ();
      }
    }
  }

  void
  SequenceReader::readFile (const fs::path &file, Scan &scan)
  {
    std::string bytes;
    readFile (file, scan, bytes);
  }

  void
  SequenceReader::readFile (const fs::path &file, Scan &scan, std::string &bytes)
  {
    requireReadable (file);
    std::error_code ec;
    if (!fs::is_regular_file (file, ec))
      throw InputError (file, "not a regular file");
    std::ifstream f (file, std::ios::binary);
    if (!f)
      throw InputError (file, std::string ("cannot open: ") + std::strerror (errno));
    // Bulk reads into a buffer of the file's size: an istreambuf_iterator copies a byte at a
    // time, which cost more than parsing the scan. The loop still takes a file that grew.
    std::error_code size_ec;
    const auto size = fs::file_size (file, size_ec);
    bytes.resize (std::max<std::size_t> (size_ec ? 0 : static_cast<std::size_t> (size) + 1, 1 << 16));
    std::size_t used = 0;
    for (;;)
    {
      f.read (&bytes[used], static_cast<std::streamsize> (bytes.size () - used));
      used += static_cast<std::size_t> (f.gcount ());
      if (!f)
        break;  // end of file (or an error, told apart below)
      bytes.resize (2 * bytes.size ());
    }
    if (f.bad ())
      throw InputError (file, "read error");
    bytes.resize (used);
    parseScan (bytes, file, scan);
  }

  void
  SequenceReader::parseScan (const std::string &bytes, const fs::path &file, Scan &scan)
  {
    scan.path = file;
    // A blob and cloud that nothing else holds are refilled in place: their memory is reused.
    if (!scan.blob || scan.blob.use_count () != 1)
      scan.blob.reset (new pcl::PCLPointCloud2);
    Eigen::Vector3d origin;
    Eigen::Quaterniond orientation;
    try
    {
      parsePcd (bytes, *scan.blob, origin, orientation);
    }
    catch (const std::runtime_error &e)
    {
      throw InputError (file, e.what ());
    }
    fromCloud (file, origin, orientation, scan);
  }

  void
  SequenceReader::fromCloud (const fs::path &file, const Eigen::Vector3d &origin, const Eigen::Quaterniond &orientation,
                             Scan &scan)
  {
    scan.path = file;
    if (!scan.blob)
      throw InputError (file, "no point cloud");
    const auto &b = *scan.blob;

    // Fields: unique names, sane layout, x y z present.
    std::set<std::string> names;
    const pcl::PCLPointField *fx = nullptr, *fy = nullptr, *fz = nullptr, *fi = nullptr, *fl = nullptr;
    for (const auto &f : b.fields)
    {
      if (f.name != "_" && !names.insert (f.name).second)
        throw InputError (file, "duplicated field '" + f.name + "'");
      const std::size_t sz = detail::typeSize (f.datatype);
      if (f.name == "_")
        continue;
      if (sz == 0)
        throw InputError (file, "field '" + f.name + "' has an unknown data type");
      if (f.offset + sz * std::max<std::uint32_t> (f.count, 1) > b.point_step)
        throw InputError (file, "field '" + f.name + "' lies outside the point");
      if (f.name == "x") fx = &f;
      else if (f.name == "y") fy = &f;
      else if (f.name == "z") fz = &f;
      else if (f.name == "intensity") fi = &f;
      else if (f.name == "label") fl = &f;
    }
    if (!fx || !fy || !fz)
      throw InputError (file, "no x, y and z fields");
    const std::uint64_t n = static_cast<std::uint64_t> (b.width) * b.height;
    if (b.row_step < static_cast<std::uint64_t> (b.width) * b.point_step ||
        b.data.size () < static_cast<std::uint64_t> (b.row_step) * b.height)
      throw InputError (file, "holds less data than its WIDTH x HEIGHT = " + std::to_string (n) + " points");

    if (!origin.allFinite () || !orientation.coeffs ().allFinite ())
      throw InputError (file, "VIEWPOINT has a NaN or Inf value");
    const double qn = orientation.norm ();
    if (!(qn > 1e-6))
      throw InputError (file, "VIEWPOINT quaternion is zero");
    if (std::abs (qn - 1.0) > 1e-2)
      throw InputError (file, "VIEWPOINT quaternion norm is " + std::to_string (qn) + ", not 1");
    scan.pose = Pose ();
    scan.pose.t = origin;
    scan.pose.q = orientation.normalized ();

    scan.has_intensity = fi != nullptr;
    scan.has_label = fl != nullptr;
    if (!scan.points || scan.points.use_count () != 1)
      scan.points.reset (new pcl::PointCloud<PointXYZIL>);
    auto &pts = *scan.points;
    detail::resizeWithRoom (pts.points, n);
    pts.width = b.width;
    pts.height = b.height;
    scan.non_finite = 0;
    std::size_t k = 0;
    for (std::uint32_t row = 0; row < b.height; ++row)
    {
      const std::uint8_t *rp = b.data.data () + static_cast<std::size_t> (row) * b.row_step;
      for (std::uint32_t col = 0; col < b.width; ++col, ++k)
      {
        const std::uint8_t *pp = rp + static_cast<std::size_t> (col) * b.point_step;
        auto &q = pts[k];
        q.x = static_cast<float> (readValue (pp + fx->offset, fx->datatype));
        q.y = static_cast<float> (readValue (pp + fy->offset, fy->datatype));
        q.z = static_cast<float> (readValue (pp + fz->offset, fz->datatype));
        q.data[3] = 1.f;
        q.intensity = fi ? static_cast<float> (readValue (pp + fi->offset, fi->datatype)) : 0.f;
        const double lab = fl ? readValue (pp + fl->offset, fl->datatype) : 0.0;
        q.label = (std::isfinite (lab) && lab >= 0.0) ? static_cast<std::uint32_t> (lab) : 0u;
        if (!(std::isfinite (q.x) && std::isfinite (q.y) && std::isfinite (q.z)))
          ++scan.non_finite;
      }
    }
    pts.is_dense = scan.non_finite == 0;
    pts.sensor_origin_ = Eigen::Vector4f (static_cast<float> (origin.x ()), static_cast<float> (origin.y ()),
                                          static_cast<float> (origin.z ()), 0.f);
    pts.sensor_orientation_ = orientation.cast<float> ();
    scan.viewpoint_origin = origin;
    scan.viewpoint_orientation = orientation;
  }

  namespace
  {
    // Each point's x y z as the file holds them, in double: a world-frame file's FLOAT64 fields
    // keep their millimetres until the local origin is subtracted.
    template <typename Visit> void
    forEachStoredXyz (const pcl::PCLPointCloud2 &b, Visit &&visit)
    {
      const pcl::PCLPointField *f[3] = {nullptr, nullptr, nullptr};
      for (const auto &field : b.fields)
        for (int a = 0; a < 3; ++a)
          if (field.name == std::string (1, static_cast<char> ('x' + a)))
            f[a] = &field;
      if (!f[0] || !f[1] || !f[2])
        return;
      std::size_t k = 0;
      for (std::uint32_t row = 0; row < b.height; ++row)
        for (std::uint32_t col = 0; col < b.width; ++col, ++k)
        {
          const std::uint8_t *pp = b.data.data () + static_cast<std::size_t> (row) * b.row_step +
                                   static_cast<std::size_t> (col) * b.point_step;
          if (!visit (k, Eigen::Vector3d (readValue (pp + f[0]->offset, f[0]->datatype),
                                          readValue (pp + f[1]->offset, f[1]->datatype),
                                          readValue (pp + f[2]->offset, f[2]->datatype))))
            return;
        }
    }
  }

  void
  toWorldFrame (const Scan &scan, bool points_in_world, pcl::PointCloud<PointXYZIL> &world,
                const Eigen::Vector3d &origin)
  {
    if (&world != scan.points.get ())
      world = *scan.points;
    Eigen::Isometry3d local = scan.pose.transform ();
    local.translation () -= origin;
    const Eigen::Isometry3f T = local.cast<float> ();
    if (!points_in_world)
      for (auto &p : world)
        p.getVector3fMap () = T * p.getVector3fMap ();
    else if (!origin.isZero () && scan.blob && world.size () == static_cast<std::size_t> (scan.blob->width) * scan.blob->height)
      forEachStoredXyz (*scan.blob, [&] (std::size_t k, const Eigen::Vector3d &p) {
        world[k].getVector3fMap () = (p - origin).cast<float> ();
        return true;
      });
    world.sensor_origin_ = Eigen::Vector4f (T.translation ().x (), T.translation ().y (), T.translation ().z (), 0.f);
    world.sensor_orientation_ = Eigen::Quaternionf (T.linear ());
  }

  Eigen::Vector3d
  localOrigin (const Scan &first, bool points_in_world)
  {
    Eigen::Vector3d where = first.pose.t;
    if (points_in_world && first.blob)
    {
      bool found = false;
      forEachStoredXyz (*first.blob, [&] (std::size_t, const Eigen::Vector3d &p) {
        found = p.allFinite ();
        if (found)
          where = p;
        return !found;
      });
    }
    const auto km = [] (double v) { return std::isfinite (v) ? std::round (v / 1000.0) * 1000.0 + 0.0 : 0.0; };  // + 0.0: no -0
    return Eigen::Vector3d (km (where.x ()), km (where.y ()), km (where.z ()));
  }
}
