#pragma once

#include <memory>
#include <mutex>
#include <vector>

namespace arcfilter
{
  namespace detail
  {
    /** Objects handed out as shared_ptrs that come back to the pool, memory and all, when the
      * last holder lets go (on whatever thread), for the next take(). A pipeline's per-scan
      * buffers are a few hundred KB each: allocated fresh per scan they went to page faults,
      * most of all with threads, whose malloc arenas give memory back to the system. */
    template <typename T>
    class RecyclingPool : public std::enable_shared_from_this<RecyclingPool<T> >
    {
      public:
        static std::shared_ptr<RecyclingPool> create () { return std::shared_ptr<RecyclingPool> (new RecyclingPool); }

        std::shared_ptr<T>
        take ()
        {
          std::unique_ptr<T> p;
          {
            std::lock_guard<std::mutex> lock (m_);
            if (!free_.empty ())
            {
              p = std::move (free_.back ());
              free_.pop_back ();
            }
          }
          if (!p)
            p.reset (new T);
          auto self = this->shared_from_this ();
          return std::shared_ptr<T> (p.release (), [self] (T *q) {
            std::lock_guard<std::mutex> lock (self->m_);
            self->free_.emplace_back (q);
          });
        }

      private:
        RecyclingPool () = default;
        std::mutex m_;
        std::vector<std::unique_ptr<T> > free_;
    };
  }
}
