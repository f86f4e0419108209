#include <arcfilter/io/pcd_parser.h>
#include <arcfilter/impl/grow.hpp>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

// liblzf, not pcl_io: the same algorithm, without pulling pcl_io (and VTK, OpenNI, boost...)
// into every program's start-up. Debian puts lzf.h in its own directory (liblzf_INCLUDE_DIRS).
#include <lzf.h>

namespace arcfilter
{
  namespace
  {
    [[noreturn]] void
    fail (const std::string &what)
    {
      throw std::runtime_error (what);
    }

    std::vector<std::string>
    words (const std::string &line)
    {
      std::vector<std::string> w;
      std::istringstream in (line);
      std::string s;
      while (in >> s)
        w.push_back (s);
      return w;
    }

    std::uint64_t
    toUnsigned (const std::string &s, const char *what)
    {
      if (s.empty () || s.size () > 12 || s.find_first_not_of ("0123456789") != std::string::npos)
        fail (std::string ("bad ") + what + " value '" + s.substr (0, 20) + "'");
      return std::stoull (s);
    }

    std::uint8_t
    datatypeOf (char type, std::uint64_t size, const std::string &field)
    {
      using F = pcl::PCLPointField;
      switch (type)
      {
        case 'F':
          if (size == 4) return F::FLOAT32;
          if (size == 8) return F::FLOAT64;
          break;
        case 'I':
          if (size == 1) return F::INT8;
          if (size == 2) return F::INT16;
          if (size == 4) return F::INT32;
          if (size == 8) return F::INT64;
          break;
        case 'U':
          if (size == 1) return F::UINT8;
          if (size == 2) return F::UINT16;
          if (size == 4) return F::UINT32;
          if (size == 8) return F::UINT64;
          break;
        default:
          fail ("field '" + field + "' has unknown TYPE '" + std::string (1, type) + "'");
      }
      fail ("field '" + field + "' has TYPE " + std::string (1, type) + " with unsupported SIZE " + std::to_string (size));
    }

    /** Parse one ascii token into the field's binary representation at dst. */
    bool
    parseAsciiValue (const char *b, const char *e, char type, std::size_t size, std::uint8_t *dst)
    {
      std::string tok (b, e);
      char *end = nullptr;
      errno = 0;
      if (type == 'F')
      {
        const double v = std::strtod (tok.c_str (), &end);
        if (end != tok.c_str () + tok.size ())
          return false;
        if (size == 4)
        {
          const float f = static_cast<float> (v);
          std::memcpy (dst, &f, 4);
        }
        else
          std::memcpy (dst, &v, 8);
        return true;
      }
      if (type == 'U')
      {
        if (!tok.empty () && tok[0] == '-')
          return false;
        const unsigned long long v = std::strtoull (tok.c_str (), &end, 10);
        if (end != tok.c_str () + tok.size () || errno == ERANGE)
          return false;
        if (size < 8 && v >> (8 * size))
          return false;
        std::memcpy (dst, &v, size);  // little-endian hosts only, as PCL
        return true;
      }
      const long long v = std::strtoll (tok.c_str (), &end, 10);
      if (end != tok.c_str () + tok.size () || errno == ERANGE)
        return false;
      if (size < 8)
      {
        const long long lim = 1ll << (8 * size - 1);
        if (v < -lim || v >= lim)
          return false;
      }
      std::memcpy (dst, &v, size);
      return true;
    }
  }

  void
  parsePcd (const std::string &bytes, pcl::PCLPointCloud2 &cloud, Eigen::Vector3d &origin,
            Eigen::Quaterniond &orientation)
  {
    std::vector<std::uint8_t> data;  // the blob's memory outlives the reset, for the next scan
    data.swap (cloud.data);
    cloud = pcl::PCLPointCloud2 ();
    data.clear ();
    cloud.data.swap (data);
    origin = Eigen::Vector3d::Zero ();
    orientation = Eigen::Quaterniond::Identity ();
    if (bytes.empty ())
      fail ("empty file (0 bytes)");

    std::vector<std::string> names, sizes, types, counts;
    bool have_width = false, have_points = false, have_fields = false, have_size = false, have_type = false;
    std::uint64_t width = 0, height = 1, points = 0;
    std::string data_kind;
    std::size_t pos = 0;
    std::size_t line_no = 0;
    while (data_kind.empty ())
    {
      if (pos >= bytes.size ())
        fail ("header ends before its DATA line");
      std::size_t eol = bytes.find ('\n', pos);
      if (eol == std::string::npos)
        eol = bytes.size ();
      std::string line = bytes.substr (pos, eol - pos);
      pos = eol + 1;
      ++line_no;
      if (line_no > 1000)
        fail ("no DATA line in the first 1000 header lines");
      if (!line.empty () && line.back () == '\r')
        line.pop_back ();
      if (line.find ('\0') != std::string::npos)
        fail ("binary bytes in the header (line " + std::to_string (line_no) + ")");
      auto w = words (line);
      if (w.empty () || w[0][0] == '#')
        continue;
      const std::string key = w[0];
      w.erase (w.begin ());
      if (key == "VERSION")
        continue;
      if (key == "FIELDS" || key == "COLUMNS")
      {
        names = w;
        have_fields = true;
      }
      else if (key == "SIZE") { sizes = w; have_size = true; }
      else if (key == "TYPE") { types = w; have_type = true; }
      else if (key == "COUNT") counts = w;
      else if (key == "WIDTH")
      {
        if (w.size () != 1) fail ("WIDTH needs one value");
        width = toUnsigned (w[0], "WIDTH");
        have_width = true;
      }
      else if (key == "HEIGHT")
      {
        if (w.size () != 1) fail ("HEIGHT needs one value");
        height = toUnsigned (w[0], "HEIGHT");
      }
      else if (key == "POINTS")
      {
        if (w.size () != 1) fail ("POINTS needs one value");
        points = toUnsigned (w[0], "POINTS");
        have_points = true;
      }
      else if (key == "VIEWPOINT")
      {
        if (w.size () != 7) fail ("VIEWPOINT needs 7 values (tx ty tz qw qx qy qz)");
        double v[7];
        for (int i = 0; i < 7; ++i)
        {
          char *end = nullptr;
          v[i] = std::strtod (w[i].c_str (), &end);
          if (end != w[i].c_str () + w[i].size ())
            fail ("VIEWPOINT value '" + w[i].substr (0, 20) + "' is not a number");
        }
        origin = Eigen::Vector3d (v[0], v[1], v[2]);
        orientation = Eigen::Quaterniond (v[3], v[4], v[5], v[6]);
      }
      else if (key == "DATA")
      {
        if (w.size () != 1) fail ("DATA needs one value");
        data_kind = w[0];
        if (data_kind != "ascii" && data_kind != "binary" && data_kind != "binary_compressed")
          fail ("unknown DATA type '" + data_kind.substr (0, 20) + "'");
      }
      else
        fail ("unknown header line '" + key.substr (0, 20) + "'");
    }

    if (!have_fields || names.empty ())
      fail ("no FIELDS line");
    if (!have_size || !have_type)
      fail ("no SIZE or TYPE line");
    if (sizes.size () != names.size () || types.size () != names.size ())
      fail ("FIELDS, SIZE and TYPE have different lengths (" + std::to_string (names.size ()) + ", " +
            std::to_string (sizes.size ()) + ", " + std::to_string (types.size ()) + ")");
    if (!counts.empty () && counts.size () != names.size ())
      fail ("FIELDS and COUNT have different lengths");
    if (!have_width)
      fail ("no WIDTH line");
    if (height == 0 && width != 0)
      fail ("HEIGHT is 0");
    const std::uint64_t n = width * height;
    if (have_points && points != n)
      fail ("POINTS " + std::to_string (points) + " disagrees with WIDTH x HEIGHT = " + std::to_string (n));

    std::set<std::string> seen;
    std::uint64_t step = 0;
    std::vector<char> type_chars;
    std::vector<std::size_t> elem_sizes;
    for (std::size_t i = 0; i < names.size (); ++i)
    {
      // PCL names padding fields "_", possibly several times.
      if (names[i] != "_" && !seen.insert (names[i]).second)
        fail ("duplicated field '" + names[i].substr (0, 40) + "'");
      if (types[i].size () != 1)
        fail ("field '" + names[i] + "' has TYPE '" + types[i].substr (0, 10) + "'");
      const std::uint64_t size = toUnsigned (sizes[i], "SIZE");
      const std::uint64_t count = counts.empty () ? 1 : toUnsigned (counts[i], "COUNT");
      if (count == 0 || count > 100000)
        fail ("field '" + names[i] + "' has COUNT " + std::to_string (count));
      pcl::PCLPointField f;
      f.name = names[i];
      f.offset = static_cast<std::uint32_t> (step);
      f.datatype = datatypeOf (types[i][0], size, names[i]);
      f.count = static_cast<std::uint32_t> (count);
      cloud.fields.push_back (f);
      type_chars.push_back (types[i][0]);
      elem_sizes.push_back (static_cast<std::size_t> (size));
      step += size * count;
      if (step > (1u << 20))
        fail ("points are larger than 1 MiB");
    }
    constexpr std::uint64_t max_bytes = 1ull << 34;  // 16 GiB: beyond any real scan
    if (n > 0 && step > 0 && n > max_bytes / step)
      fail ("WIDTH x HEIGHT = " + std::to_string (n) + " points is too large");
    cloud.width = static_cast<std::uint32_t> (width);
    cloud.height = static_cast<std::uint32_t> (n == 0 ? (height == 0 ? 0 : height) : height);
    cloud.point_step = static_cast<std::uint32_t> (step);
    cloud.row_step = static_cast<std::uint32_t> (step * width);
    cloud.is_bigendian = false;
    const std::size_t total = static_cast<std::size_t> (n * step);

    const std::size_t avail = pos <= bytes.size () ? bytes.size () - pos : 0;
    // Bytes after the binary data are ignored, as PCL does: its own writer leaves some.
    if (data_kind == "binary")
    {
      if (avail < total)
        fail ("truncated binary data: " + std::to_string (avail) + " of " + std::to_string (total) + " bytes");
      detail::reserveWithRoom (cloud.data, total);
      cloud.data.assign (bytes.begin () + static_cast<std::ptrdiff_t> (pos),
                         bytes.begin () + static_cast<std::ptrdiff_t> (pos + total));
    }
    else if (data_kind == "binary_compressed")
    {
      if (avail < 8)
        fail ("truncated compressed data: no block sizes");
      std::uint32_t csize, usize;
      std::memcpy (&csize, bytes.data () + pos, 4);
      std::memcpy (&usize, bytes.data () + pos + 4, 4);
      if (usize != total)
        fail ("compressed block holds " + std::to_string (usize) + " bytes, the header needs " + std::to_string (total));
      // LZF expands at most about 100x; a bigger claim is corrupt, and must not cost the memory.
      if (total > 256ull * csize + 4096)
        fail ("corrupt compressed block (" + std::to_string (csize) + " bytes cannot hold " + std::to_string (total) + ")");
      if (csize > avail - 8)
        fail ("truncated compressed data: " + std::to_string (avail - 8) + " of " + std::to_string (csize) + " bytes");
      std::vector<std::uint8_t> soa (total);
      if (total > 0)
      {
        const unsigned got = lzf_decompress (bytes.data () + pos + 8, csize, soa.data (), static_cast<unsigned> (total));
        if (got != total)
          fail ("corrupt compressed block");
      }
      // binary_compressed stores each field for all points, one field after another.
      detail::resizeWithRoom (cloud.data, total);
      std::size_t src = 0;
      for (const auto &f : cloud.fields)
      {
        const std::size_t fbytes = elem_sizes[static_cast<std::size_t> (&f - cloud.fields.data ())] * f.count;
        for (std::size_t i = 0; i < n; ++i)
        {
          std::memcpy (cloud.data.data () + i * step + f.offset, soa.data () + src, fbytes);
          src += fbytes;
        }
      }
    }
    else
    {
      // Every value takes at least two characters: refuse before allocating for a lying header.
      std::uint64_t values = 0;
      for (const auto &f : cloud.fields)
        values += f.count;
      if (total > (64u << 20) && n * values * 2 > avail + 1)
        fail ("truncated ascii data: " + std::to_string (avail) + " bytes cannot hold " + std::to_string (n) + " points");
      detail::reserveWithRoom (cloud.data, total);
      cloud.data.assign (total, 0);
      std::size_t p = pos;
      for (std::size_t i = 0; i < n; ++i)
      {
        // Next non-empty, non-comment line.
        std::size_t eol;
        while (true)
        {
          if (p >= bytes.size ())
            fail ("truncated ascii data: " + std::to_string (i) + " of " + std::to_string (n) + " points");
          eol = bytes.find ('\n', p);
          if (eol == std::string::npos)
            eol = bytes.size ();
          std::size_t a = p;
          while (a < eol && (bytes[a] == ' ' || bytes[a] == '\t' || bytes[a] == '\r'))
            ++a;
          if (a < eol && bytes[a] != '#')
            break;
          p = eol + 1;
        }
        const char *c = bytes.data () + p;
        const char *end = bytes.data () + eol;
        std::uint8_t *dst = cloud.data.data () + i * step;
        for (std::size_t fi = 0; fi < cloud.fields.size (); ++fi)
          for (std::uint32_t k = 0; k < cloud.fields[fi].count; ++k)
          {
            while (c < end && (*c == ' ' || *c == '\t' || *c == '\r'))
              ++c;
            const char *b = c;
            while (c < end && *c != ' ' && *c != '\t' && *c != '\r')
              ++c;
            if (b == c)
              fail ("ascii point " + std::to_string (i) + " has too few values");
            if (!parseAsciiValue (b, c, type_chars[fi], elem_sizes[fi],
                                  dst + cloud.fields[fi].offset + k * elem_sizes[fi]))
              fail ("ascii point " + std::to_string (i) + ": bad value '" + std::string (b, std::min<std::size_t> (c - b, 20)) +
                    "' for field '" + cloud.fields[fi].name + "'");
          }
        while (c < end && (*c == ' ' || *c == '\t' || *c == '\r'))
          ++c;
        if (c != end)
          fail ("ascii point " + std::to_string (i) + " has more values than the header's fields");
        p = eol + 1;
      }
      // Lines left over mean the header's WIDTH x HEIGHT undercounts the data.
      for (std::size_t q = p; q < bytes.size (); ++q)
        if (bytes[q] != ' ' && bytes[q] != '\t' && bytes[q] != '\r' && bytes[q] != '\n')
        {
          const std::size_t eol = bytes.find ('\n', q);
          const std::size_t a = q;
          if (bytes[a] == '#')
          {
            if (eol == std::string::npos)
              break;
            q = eol;
            continue;
          }
          fail ("more ascii data than WIDTH x HEIGHT = " + std::to_string (n) + " points");
        }
    }
    cloud.is_dense = false;  // decided by the caller once the points have been looked at
  }
}
