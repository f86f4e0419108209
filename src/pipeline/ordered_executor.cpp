#include "pipeline/ordered_executor.h"

#include <algorithm>

namespace arcfilter
{
  namespace detail
  {
    OrderedExecutor::OrderedExecutor (bool background, std::size_t depth) : depth_ (std::max<std::size_t> (depth, 1))
    {
      if (background)
        thread_ = std::thread ([this] { run (); });
    }

    OrderedExecutor::~OrderedExecutor ()
    {
      if (!thread_.joinable ())
        return;
      {
        std::lock_guard<std::mutex> lock (m_);
        stop_ = true;
        queue_.clear ();
      }
      changed_.notify_all ();
      thread_.join ();
    }

    void
    OrderedExecutor::rethrowIfFailed ()
    {
      if (error_)
      {
        // Once only: the run's error handling drains again before it writes the map.
        const std::exception_ptr e = error_;
        error_ = nullptr;
        failed_once_ = true;
        std::rethrow_exception (e);
      }
    }

    void
    OrderedExecutor::post (std::function<void ()> job)
    {
      if (!thread_.joinable ())
      {
        job ();
        return;
      }
      std::unique_lock<std::mutex> lock (m_);
      changed_.wait (lock, [this] { return error_ || failed_once_ || queue_.size () < depth_; });
      rethrowIfFailed ();
      if (failed_once_)
        return;  // a job failed: nothing after it runs
      queue_.push_back (std::move (job));
      changed_.notify_all ();
    }

    void
    OrderedExecutor::drain ()
    {
      if (!thread_.joinable ())
        return;
      std::unique_lock<std::mutex> lock (m_);
      changed_.wait (lock, [this] { return (queue_.empty () && !busy_) || error_; });
      rethrowIfFailed ();
    }

    void
    OrderedExecutor::poke ()
    {
      {
        std::lock_guard<std::mutex> lock (m_);
        poked_ = true;
      }
      changed_.notify_all ();
    }

    void
    OrderedExecutor::setIdleWork (std::function<bool ()> urgent, std::function<bool ()> spare)
    {
      {
        std::lock_guard<std::mutex> lock (m_);
        urgent_ = std::move (urgent);
        spare_ = std::move (spare);
        poked_ = true;  // the thread may already be asleep, waiting for a job
      }
      changed_.notify_all ();
    }

    bool
    OrderedExecutor::runIdle (std::unique_lock<std::mutex> &lock, std::function<bool ()> &fn)
    {
      if (!fn)
        return false;
      // A poke while it runs leaves poked_ set, so the wait after it cannot miss one.
      poked_ = false;
      lock.unlock ();
      bool did = false;
      try
      {
        did = fn ();  // only this thread changes urgent_ and spare_ after the first post()
      }
      catch (...)
      {
        lock.lock ();
        error_ = std::current_exception ();  // reported by the next post() or drain()
        urgent_ = nullptr;
        spare_ = nullptr;
        changed_.notify_all ();
        return true;
      }
      lock.lock ();
      return did;
    }

    void
    OrderedExecutor::run ()
    {
      std::unique_lock<std::mutex> lock (m_);
      for (;;)
      {
        if (stop_)
          return;
        if (runIdle (lock, urgent_) || stop_)
          continue;
        if (!queue_.empty ())
        {
          std::function<void ()> job = std::move (queue_.front ());
          queue_.pop_front ();
          busy_ = true;
          lock.unlock ();
          std::exception_ptr error;
          try
          {
            job ();
          }
          catch (...)
          {
            error = std::current_exception ();
          }
          lock.lock ();
          busy_ = false;
          if (error)
          {
            error_ = error;
            queue_.clear ();  // nothing after the failing job runs
          }
          changed_.notify_all ();
          continue;
        }
        if (runIdle (lock, spare_))
          continue;
        changed_.wait (lock, [this] { return stop_ || !queue_.empty () || ((urgent_ || spare_) && poked_); });
      }
    }
  }
}
