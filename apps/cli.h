#pragma once

// The command line of every tool: one way to parse, to report a bad option and to exit.
// Exit codes (docs/reliability.md): 0 success (and --help, --version), 1 a refused or failed
// run, 2 a command-line error.
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

namespace arcfilter_apps
{
  constexpr int kUsageError = 2;

  /** \a s fit for one line on a terminal: control bytes and bytes that are not UTF-8 (a binary
    * file's header echoed in a message) as \xNN; valid UTF-8 (a path with accents) as it is. */
  inline std::string
  printable (const std::string &s)
  {
    std::string out;
    auto hex = [&] (unsigned char c) {
      static const char *digits = "0123456789abcdef";
      out += "\\x";
      out += digits[c >> 4];
      out += digits[c & 15];
    };
    for (std::size_t i = 0; i < s.size ();)
    {
      const auto c = static_cast<unsigned char> (s[i]);
      std::size_t len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
      bool ok = len > 0 && i + len <= s.size () && !(len == 1 && (c < 0x20 || c == 0x7f));
      std::uint32_t cp = len == 1 ? c : len == 2 ? (c & 0x1f) : len == 3 ? (c & 0x0f) : (c & 0x07);
      for (std::size_t k = 1; ok && k < len; ++k)
      {
        const auto b = static_cast<unsigned char> (s[i + k]);
        ok = (b >> 6) == 2;
        cp = (cp << 6) | (b & 0x3f);
      }
      // Overlong forms, surrogates, beyond U+10FFFF, and the C1 controls (a terminal obeys them).
      static const std::uint32_t least[5] = {0, 0, 0x80, 0x800, 0x10000};
      ok = ok && cp >= least[len] && !(cp >= 0xd800 && cp <= 0xdfff) && cp <= 0x10ffff && !(cp >= 0x80 && cp <= 0x9f);
      if (!ok)
      {
        hex (c);
        ++i;
        continue;
      }
      out.append (s, i, len);
      i += len;
    }
    return out;
  }

  /** One line, "TOOL: error: WHAT (see --help)", and the usage exit code. */
  inline int
  usageError (const CLI::App &app, const std::string &what)
  {
    std::fprintf (stderr, "%s: error: %s (see --help)\n", app.get_name ().c_str (), printable (what).c_str ());
    return kUsageError;
  }


  namespace detail
  {
    inline std::string
    shortNumber (double v)
    {
      std::ostringstream o;
      o << v;  // 6 significant digits: a bound reads as written, not as 300 digits
      return o.str ();
    }

    // The value of a floating-point option, or why it is none.
    inline bool
    finiteValue (const std::string &s, double &v, std::string &why)
    {
      char *end = nullptr;
      v = std::strtod (s.c_str (), &end);
      if (end == s.c_str () || *end != '\0')
        return why = "'" + s + "' is not a number", false;
      if (!std::isfinite (v))
        return why = "NaN and Inf are not allowed (got '" + s + "')", false;
      return true;
    }
  }

  /** A floating-point value in [lo, hi] (an open bound when the flag says so). */
  inline CLI::Validator
  Within (double lo, double hi, bool lo_open = false, bool hi_open = false)
  {
    const std::string range = std::string (lo_open ? "(" : "[") + detail::shortNumber (lo) + ", " +
                              detail::shortNumber (hi) + (hi_open ? ")" : "]");
    return CLI::Validator (
      [=] (std::string &s) -> std::string {
        double v;
        std::string why;
        if (!detail::finiteValue (s, v, why))
          return why;
        if (v < lo || v > hi || (lo_open && v == lo) || (hi_open && v == hi))
          return "must be in " + range + " (got " + s + ")";
        return std::string ();
      },
      "in " + range);
  }

  /** A finite value above \a lo (at or above it when \a open is false). */
  inline CLI::Validator
  AtLeast (double lo, bool open, const std::string &name)
  {
    const std::string bound = std::string (open ? "> " : ">= ") + detail::shortNumber (lo);
    return CLI::Validator (
      [=] (std::string &s) -> std::string {
        double v;
        std::string why;
        if (!detail::finiteValue (s, v, why))
          return why;
        return (open ? v > lo : v >= lo) ? std::string () : "must be " + bound + " (got " + s + ")";
      },
      name);
  }

  /** A finite value > 0. */
  inline CLI::Validator Positive () { return AtLeast (0.0, true, "POSITIVE"); }

  /** A finite value >= 0. */
  inline CLI::Validator NonNegative () { return AtLeast (0.0, false, "NONNEGATIVE"); }

  /** "auto", or a finite value > 0. */
  inline CLI::Validator
  AutoOrPositive ()
  {
    const CLI::Validator positive = Positive ();
    return CLI::Validator (
      [positive] (std::string &s) -> std::string { return s == "auto" ? std::string () : positive (s); }, "auto|POSITIVE");
  }

  /** Parse; returns -1 to go on, else the exit code. Every floating-point option, checked or
    * not, refuses NaN and Inf: a NaN radius or threshold compares false with everything and
    * would silently switch a rule off. */
  inline int
  parse (CLI::App &app, const std::vector<std::string> &args)
  {
    try
    {
      std::vector<std::string> reversed (args.rbegin (), args.rend ());  // CLI11 takes them last first
      app.parse (reversed);
    }
    catch (const CLI::Success &e)  // --help, --version
    {
      return app.exit (e);
    }
    catch (const CLI::ParseError &e)
    {
      return usageError (app, e.what ());
    }
    for (const CLI::Option *o : app.get_options ())
    {
      const std::string type = o->get_type_name ();
      for (const auto &r : o->results ())
      {
        if (type.rfind ("FLOAT", 0) == 0)
        {
          double v;
          std::string why;
          if (!detail::finiteValue (r, v, why))
            return usageError (app, o->get_name () + ": " + why);
        }
        // Whole numbers in decimal: the parser also takes 010 as octal, 0x10 as hex, and -1 for
        // an unsigned option as 18446744073709551615.
        else if (type.rfind ("INT", 0) == 0 || type.rfind ("UINT", 0) == 0)
        {
          const bool sign_ok = type.rfind ("INT", 0) == 0;
          std::size_t k = sign_ok && !r.empty () && r[0] == '-' ? 1 : 0;
          bool digits = k < r.size ();
          for (; k < r.size (); ++k)
            digits = digits && std::isdigit (static_cast<unsigned char> (r[k]));
          if (!digits || (r.size () > 1 + (r[0] == '-') && r[r[0] == '-'] == '0'))
            return usageError (app, o->get_name () + ": '" + r + "' is not a whole number" +
                                      (sign_ok ? "" : " >= 0"));
        }
      }
    }
    return -1;
  }

  /** parse() of the command line. */
  inline int
  parse (CLI::App &app, int argc, char **argv)
  {
    return parse (app, std::vector<std::string> (argv + (argc > 0 ? 1 : 0), argv + argc));
  }
}

/** Parse the command line of \a app, returning from main() on --help, --version or an error. */
#define ARCFILTER_PARSE(app, argc, argv)                                   \
  do                                                                       \
  {                                                                        \
    const int arcfilter_parse_rc = arcfilter_apps::parse (app, argc, argv); \
    if (arcfilter_parse_rc >= 0)                                           \
      return arcfilter_parse_rc;                                           \
  } while (false)
