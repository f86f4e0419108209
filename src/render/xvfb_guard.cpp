// A private Xvfb for off-screen VTK rendering without a display, never left running.
#include <arcfilter/render/render_error.h>
#include <arcfilter/render/xvfb_guard.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstddef>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

namespace arcfilter
{
  namespace render
  {
    namespace
    {
      // The running server, for the signal handlers and the atexit hook (async-signal-safe reads).
      std::atomic<pid_t> g_xvfb_pid{-1};

      const int kFatalSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL};
      constexpr int kNumFatal = sizeof (kFatalSignals) / sizeof (kFatalSignals[0]);
      struct sigaction g_old_actions[kNumFatal];
      bool g_installed[kNumFatal] = {};

      void
      onFatalSignal (int sig)
      {
        const pid_t p = g_xvfb_pid.exchange (-1);
        if (p > 0)
        {
          // Stop and reap it (up to 2 s, then SIGKILL): no zombie left for a lazy init either.
          // kill, waitpid and nanosleep are async-signal-safe.
          const int saved_errno = errno;
          ::kill (p, SIGTERM);
          bool reaped = false;
          for (int i = 0; i < 200 && !reaped; ++i)
          {
            const pid_t r = ::waitpid (p, nullptr, WNOHANG);
            reaped = r == p || (r < 0 && errno == ECHILD);
            if (!reaped)
            {
              timespec ts{0, 10 * 1000 * 1000};
              ::nanosleep (&ts, nullptr);
            }
          }
          if (!reaped)
          {
            ::kill (p, SIGKILL);
            ::waitpid (p, nullptr, 0);
          }
          errno = saved_errno;
        }
        // SA_RESETHAND already restored the default action; SA_NODEFER lets this take effect now.
        ::raise (sig);
      }

      void
      atExitKill ()
      {
        const pid_t p = g_xvfb_pid.exchange (-1);
        if (p > 0)
        {
          ::kill (p, SIGTERM);
          ::waitpid (p, nullptr, 0);
        }
      }

      void
      installHandlers ()
      {
        static bool at_exit_registered = false;
        if (!at_exit_registered)
          at_exit_registered = std::atexit (atExitKill) == 0;
        for (int i = 0; i < kNumFatal; ++i)
        {
          struct sigaction old{};
          if (::sigaction (kFatalSignals[i], nullptr, &old) != 0)
            continue;
          if (!(old.sa_flags & SA_SIGINFO) && old.sa_handler == SIG_IGN)
            continue;   // an ignored signal stays ignored
          struct sigaction sa{};
          sa.sa_handler = onFatalSignal;
          sigemptyset (&sa.sa_mask);
          sa.sa_flags = SA_RESETHAND | SA_NODEFER;
          if (::sigaction (kFatalSignals[i], &sa, &g_old_actions[i]) == 0)
            g_installed[i] = true;
        }
      }

      void
      restoreHandlers ()
      {
        for (int i = 0; i < kNumFatal; ++i)
          if (g_installed[i])
          {
            ::sigaction (kFatalSignals[i], &g_old_actions[i], nullptr);
            g_installed[i] = false;
          }
      }

      double
      nowSeconds ()
      {
        timespec ts{};
        ::clock_gettime (CLOCK_MONOTONIC, &ts);
        return ts.tv_sec + ts.tv_nsec * 1e-9;
      }

      /** SIGTERM, wait up to \a grace seconds, then SIGKILL; always reaps. */
      void
      terminateAndReap (pid_t pid, double grace)
      {
        if (pid <= 0)
          return;
        ::kill (pid, SIGTERM);
        const double until = nowSeconds () + grace;
        while (true)
        {
          const pid_t r = ::waitpid (pid, nullptr, WNOHANG);
          if (r == pid || (r < 0 && errno == ECHILD))
            return;
          if (r < 0 && errno == EINTR)
            continue;
          if (nowSeconds () > until)
            break;
          ::usleep (5000);
        }
        ::kill (pid, SIGKILL);
        while (::waitpid (pid, nullptr, 0) < 0 && errno == EINTR) {}
      }

      std::string
      lastLineOf (int fd)
      {
        std::string text;
        if (::lseek (fd, 0, SEEK_SET) == 0)
        {
          char buf[4096];
          ssize_t n;
          while ((n = ::read (fd, buf, sizeof buf)) > 0)
            text.append (buf, static_cast<std::size_t> (n));
        }
        // Xvfb chatters (xkbcomp warnings, "_XSERVTransmkdir"); its fatal reason comes near the end.
        std::vector<std::string> lines;
        std::size_t start = 0;
        while (start < text.size ())
        {
          std::size_t end = text.find ('\n', start);
          if (end == std::string::npos)
            end = text.size ();
          std::string line = text.substr (start, end - start);
          if (line.find_first_not_of (" \t\r") != std::string::npos)
            lines.push_back (line);
          start = end + 1;
        }
        // "Fatal server error:" puts its reason on the next line, after an "(EE) " tag.
        for (std::size_t k = lines.size (); k-- > 0;)
          if (lines[k].find ("Fatal server error") != std::string::npos && k + 1 < lines.size ())
          {
            std::string reason = lines[k + 1];
            if (reason.rfind ("(EE) ", 0) == 0)
              reason = reason.substr (5);
            const std::size_t tag = reason.find ("(EE)");
            if (tag != std::string::npos)
              reason.erase (tag);
            if (reason.find_first_not_of (" \t\r") != std::string::npos)
              return "Fatal server error: " + reason;
          }
        for (auto it = lines.rbegin (); it != lines.rend (); ++it)
          if (it->find ("Fatal") != std::string::npos || it->find ("rror") != std::string::npos)
            return *it;
        return lines.empty () ? std::string ("no message") : lines.back ();
      }

      bool
      connectUnix (const std::string &path, bool abstract)
      {
        const int fd = ::socket (AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (fd < 0)
          return false;
        sockaddr_un addr{};
        addr.sun_family = AF_UNIX;
        socklen_t len;
        if (abstract)
        {
          if (path.size () + 1 > sizeof (addr.sun_path))
          {
            ::close (fd);
            return false;
          }
          addr.sun_path[0] = '\0';
          std::memcpy (addr.sun_path + 1, path.data (), path.size ());
          len = static_cast<socklen_t> (offsetof (sockaddr_un, sun_path) + 1 + path.size ());
        }
        else
        {
          if (path.size () >= sizeof (addr.sun_path))
          {
            ::close (fd);
            return false;
          }
          std::memcpy (addr.sun_path, path.c_str (), path.size () + 1);
          len = static_cast<socklen_t> (sizeof (addr));
        }
        const bool ok = ::connect (fd, reinterpret_cast<sockaddr *> (&addr), len) == 0;
        ::close (fd);
        return ok;
      }
    }

    bool
    XvfbGuard::haveDisplay ()
    {
      const char *d = std::getenv ("DISPLAY");
      return d != nullptr && *d != '\0';
    }

    std::string
    XvfbGuard::findXvfb ()
    {
      const char *path = std::getenv ("PATH");
      std::string dirs = path ? path : "";
      std::size_t start = 0;
      while (start <= dirs.size ())
      {
        std::size_t end = dirs.find (':', start);
        if (end == std::string::npos)
          end = dirs.size ();
        std::string dir = dirs.substr (start, end - start);
        if (dir.empty ())
          dir = ".";
        const std::string candidate = dir + "/Xvfb";
        struct stat st{};
        if (::stat (candidate.c_str (), &st) == 0 && S_ISREG (st.st_mode) && ::access (candidate.c_str (), X_OK) == 0)
          return candidate;
        start = end + 1;
      }
      return {};
    }

    bool
    XvfbGuard::displayReachable (const std::string &display)
    {
      std::string d = display;
      if (d.rfind ("unix:", 0) == 0)
        d = d.substr (4);
      if (d.empty () || d[0] != ':')
        return true;   // host:N (TCP) or something else: let Xlib judge
      std::size_t i = 1;
      while (i < d.size () && std::isdigit (static_cast<unsigned char> (d[i])))
        ++i;
      if (i == 1 || (i < d.size () && d[i] != '.'))
        return true;
      const std::string sock = "/tmp/.X11-unix/X" + d.substr (1, i - 1);
      return connectUnix (sock, false) || connectUnix (sock, true);
    }

    bool
    XvfbGuard::tryStart (const std::string &exe, int width, int height, int display, std::string &why)
    {
      int ready[2];
      if (::pipe2 (ready, O_CLOEXEC) != 0)
        throw RenderError (std::string ("cannot start Xvfb: pipe: ") + std::strerror (errno));
      char log_name[] = "/tmp/arcfilter-xvfb-XXXXXX";
      const int log_fd = ::mkostemp (log_name, O_CLOEXEC);
      if (log_fd >= 0)
        ::unlink (log_name);
      const int null_fd = ::open ("/dev/null", O_RDONLY | O_CLOEXEC);

      const std::string screen = std::to_string (std::max (width, 1024) + 16) + "x" +
                                 std::to_string (std::max (height, 768) + 16) + "x24";
      const std::string fd_arg = std::to_string (ready[1]);
      // -noreset: an X server resets when its last client leaves and refuses connections while it
      // does, so the second of two renders in a row (--separate) could fail to connect.
      std::vector<std::string> args = {exe, ":" + std::to_string (display), "-displayfd", fd_arg, "-screen", "0",
                                       screen, "-nolisten", "tcp", "-noreset"};
      std::vector<char *> argv;
      for (auto &a : args)
        argv.push_back (a.data ());
      argv.push_back (nullptr);

      const pid_t parent = ::getpid ();
      // Handlers before fork: a signal between fork and bookkeeping then still finds the pid.
      installHandlers ();
      const pid_t pid = ::fork ();
      if (pid < 0)
      {
        const int err = errno;
        restoreHandlers ();
        ::close (ready[0]);
        ::close (ready[1]);
        if (log_fd >= 0) ::close (log_fd);
        if (null_fd >= 0) ::close (null_fd);
        throw RenderError (std::string ("cannot start Xvfb: fork: ") + std::strerror (err));
      }
      if (pid == 0)
      {
        // Child: only async-signal-safe calls from here on.
        ::prctl (PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid () != parent)
          ::_exit (127);
        sigset_t all;
        sigemptyset (&all);
        ::sigprocmask (SIG_SETMASK, &all, nullptr);
        for (int s : kFatalSignals)
          ::signal (s, SIG_DFL);
        if (null_fd >= 0)
          ::dup2 (null_fd, 0);
        if (log_fd >= 0)
        {
          ::dup2 (log_fd, 1);
          ::dup2 (log_fd, 2);
        }
        ::fcntl (ready[1], F_SETFD, 0);   // the -displayfd pipe must survive exec
        ::execv (argv[0], argv.data ());
        ::_exit (127);
      }
      g_xvfb_pid.store (pid);
      pid_ = pid;
      ::close (ready[1]);
      if (null_fd >= 0)
        ::close (null_fd);

      // Xvfb writes "N\n" to the pipe once it accepts connections; EOF means it died.
      std::string number;
      bool done = false;
      const double until = nowSeconds () + 20.0;
      while (!done)
      {
        const int left_ms = static_cast<int> ((until - nowSeconds ()) * 1000.0);
        if (left_ms <= 0)
          break;
        pollfd pfd{ready[0], POLLIN, 0};
        const int r = ::poll (&pfd, 1, left_ms);
        if (r < 0 && errno == EINTR)
          continue;
        if (r <= 0)
          break;
        char buf[64];
        const ssize_t n = ::read (ready[0], buf, sizeof buf);
        if (n < 0 && errno == EINTR)
          continue;
        if (n <= 0)
          break;
        for (ssize_t k = 0; k < n && !done; ++k)
        {
          if (buf[k] == '\n')
            done = true;
          else if (std::isdigit (static_cast<unsigned char> (buf[k])))
            number += buf[k];
        }
      }
      ::close (ready[0]);
      if (!done || number.empty ())
      {
        why = log_fd >= 0 ? lastLineOf (log_fd) : std::string ("no message");
        stop ();
        if (log_fd >= 0)
          ::close (log_fd);
        return false;
      }
      if (log_fd >= 0)
        ::close (log_fd);
      return true;
    }

    int
    XvfbGuard::displayCandidate (int attempt)
    {
      return 100 + static_cast<int> ((static_cast<unsigned> (::getpid ()) * 31u + 7919u * static_cast<unsigned> (attempt)) % 30000u);
    }

    XvfbGuard::XvfbGuard (int width, int height, bool force)
    {
      if (haveDisplay () && !force)
        return;
      if (g_xvfb_pid.load () > 0)
        return;   // this process already runs one (an outer guard): DISPLAY points at it
      const std::string exe = findXvfb ();
      if (exe.empty ())
        throw RenderError ("Xvfb not found; install the 'xvfb' package (or set DISPLAY)");

      // A display number of this process's own, not the lowest free one (-displayfd's choice): a
      // server that another process is shutting down on the lowest number may remove its socket
      // after giving up the lock, so a new server there could lose its socket and every client
      // its connection ("bad X server connection"). A number taken is skipped.
      for (int attempt = 0;; ++attempt)
      {
        const int candidate = displayCandidate (attempt);
        std::string why;
        if (tryStart (exe, width, height, candidate, why))
        {
          display_number_ = candidate;
          break;
        }
        const bool taken = why.find ("already active") != std::string::npos || why.find ("listening sockets") != std::string::npos;
        if (attempt >= 8 || !taken)
          throw RenderError ("Xvfb failed to start: " + why);
      }

      const char *old = std::getenv ("DISPLAY");
      had_display_ = old != nullptr;
      if (old)
        old_display_ = old;
      ::setenv ("DISPLAY", display ().c_str (), 1);
    }

    XvfbGuard::~XvfbGuard ()
    {
      stop ();
    }

    void
    XvfbGuard::stop ()
    {
      if (pid_ <= 0)
        return;
      const pid_t pid = pid_;
      pid_ = -1;
      pid_t expected = pid;
      g_xvfb_pid.compare_exchange_strong (expected, -1);
      terminateAndReap (pid, 3.0);
      restoreHandlers ();
      if (display_number_ >= 0)
      {
        if (had_display_)
          ::setenv ("DISPLAY", old_display_.c_str (), 1);
        else
          ::unsetenv ("DISPLAY");
      }
    }

    std::string
    XvfbGuard::display () const
    {
      return display_number_ >= 0 ? ":" + std::to_string (display_number_) : std::string ();
    }
  }
}
