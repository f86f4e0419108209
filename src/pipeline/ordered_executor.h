#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace arcfilter
{
  namespace detail
  {
    /** Runs jobs one at a time in the order they were posted, on a thread of its own or, when
      * not \a background, at once in post(). The pipeline posts every side effect of a filtered
      * scan (file, map, metrics, report), so with a thread they overlap the filtering of the next
      * scan and happen exactly as they would inline. After a job throws, the jobs after it are
      * dropped and the exception is rethrown by the next post() or drain(), as it would have
      * been inline; nothing after the failing job happens. */
    class OrderedExecutor
    {
      public:
        explicit OrderedExecutor (bool background, std::size_t depth = 4);
        ~OrderedExecutor ();
        OrderedExecutor (const OrderedExecutor &) = delete;
        OrderedExecutor &operator= (const OrderedExecutor &) = delete;

        /** Queue \a job (waits while \a depth jobs are queued); rethrows an earlier job's error. */
        void post (std::function<void ()> job);
        /** Wait until every posted job has run; rethrows the first job error. */
        void drain ();
        /** Background only, before the first post(): work for the thread between jobs, each
          * returning whether it did anything. \a urgent goes before the queued jobs, \a spare
          * after them: the pipeline reads the next scans before it applies effects, and reads
          * further ahead and prepares with what time is left. Either may be empty. */
        void setIdleWork (std::function<bool ()> urgent, std::function<bool ()> spare);
        /** There may be idle work again: wake the thread if it sleeps. */
        void poke ();

      private:
        void run ();
        void rethrowIfFailed ();

        std::mutex m_;
        std::condition_variable changed_;
        std::deque<std::function<void ()> > queue_;
        std::size_t depth_;
        bool busy_ = false, stop_ = false;
        bool failed_once_ = false;  // a job's error was rethrown: later jobs are dropped
        bool poked_ = false;
        std::function<bool ()> urgent_, spare_;
        // Run idle work \a fn (lock held on entry and exit): whether it did anything (or threw).
        bool runIdle (std::unique_lock<std::mutex> &lock, std::function<bool ()> &fn);
        std::exception_ptr error_;
        std::thread thread_;
    };
  }
}
