#pragma once

#include <string>
#include <sys/types.h>

namespace arcfilter
{
  namespace render
  {
    /** \brief Runs a private Xvfb X server for as long as it lives, when there is no display.
      *
      * Debian's VTK renders only through X, even off screen. When DISPLAY is unset or empty (or
      * \a force is set), the constructor starts `Xvfb -displayfd FD -screen 0 WxHx24 -nolisten tcp`
      * (Xvfb itself picks a free display number), waits until it accepts connections and points
      * DISPLAY at it; the destructor stops it (SIGTERM, then SIGKILL after 3 s), reaps it and
      * restores DISPLAY. Xvfb is also stopped when this process dies: on SIGINT, SIGTERM, SIGHUP,
      * SIGQUIT, SIGABRT, SIGSEGV, SIGBUS, SIGFPE and SIGILL the server is killed and the signal is
      * re-raised with its default action (so the process ends, even if it had its own handler);
      * on exit() through an atexit hook; and on anything else (SIGKILL) through
      * PR_SET_PDEATHSIG. Not thread-safe: DISPLAY is process-wide; use one guard at a time.
      */
    class XvfbGuard
    {
      public:
        /** \brief Start Xvfb if needed, with a screen of at least \a width x \a height.
          * \throws RenderError "Xvfb not found; install the 'xvfb' package (or set DISPLAY)" when
          *   it is not on PATH, or "Xvfb failed to start: ..." with its last message.
          */
        XvfbGuard (int width, int height, bool force = false);
        /** \brief Stop the server (if this guard started one) and restore DISPLAY. */
        ~XvfbGuard ();
        XvfbGuard (const XvfbGuard &) = delete;
        XvfbGuard &operator= (const XvfbGuard &) = delete;

        /** \brief Stop now (idempotent); the destructor then does nothing. */
        void stop ();
        /** \brief True while this guard runs a server. */
        bool active () const { return pid_ > 0; }
        /** \brief The server's process id, or -1. */
        pid_t pid () const { return pid_; }
        /** \brief The display, e.g. ":99", or "" when none was started. */
        std::string display () const;

        /** \brief True when DISPLAY is set and not empty. */
        static bool haveDisplay ();
        /** \brief Full path of the Xvfb executable found on PATH, or "". */
        static std::string findXvfb ();
        /** \brief Check that an X display named like ":N" (or "unix:N", ":N.S") accepts
          * connections; other forms (host:N) are assumed fine.
          */
        static bool displayReachable (const std::string &display);

        /** \brief The display number this process tries at \a attempt (0, 1, ...): its own,
          * from its pid, so that concurrent processes do not race for the lowest free one. */
        static int displayCandidate (int attempt);

      private:
        // Start Xvfb on :display; false with \a why (its last words) when it did not come up.
        bool tryStart (const std::string &exe, int width, int height, int display, std::string &why);
        pid_t pid_ = -1;
        int display_number_ = -1;
        bool had_display_ = false;
        std::string old_display_;
    };
  }
}
