#include <arcfilter/io/scan_prefetcher.h>

#include <algorithm>

#include "common/recycling_pool.h"

namespace arcfilter
{
  namespace
  {
    struct Pools
    {
      std::shared_ptr<detail::RecyclingPool<pcl::PointCloud<PointXYZIL> > > clouds =
        detail::RecyclingPool<pcl::PointCloud<PointXYZIL> >::create ();
      std::shared_ptr<detail::RecyclingPool<pcl::PCLPointCloud2> > blobs = detail::RecyclingPool<pcl::PCLPointCloud2>::create ();
    };

    // A scan to read into: the parser refills a cloud and blob that nothing else holds in place.
    void
    lend (Scan &scan, const std::shared_ptr<void> &pools)
    {
      auto &p = *static_cast<Pools *> (pools.get ());
      scan.points = p.clouds->take ();
      scan.blob = p.blobs->take ();
    }
  }

  ScanPrefetcher::ScanPrefetcher (SequenceReader &reader, bool points_in_world, bool skip_bad, bool background,
                                  std::size_t depth, Prepare prepare, unsigned threads, const Eigen::Vector3d &origin)
    : reader_ (reader), points_in_world_ (points_in_world), skip_bad_ (skip_bad), origin_ (origin), depth_ (std::max<std::size_t> (depth, 1)),
      prepare_ (std::move (prepare)), pools_ (std::make_shared<Pools> ()), claim_ (reader.position ()), deliver_ (reader.position ()), end_ (reader.size ())
  {
    driven_ = background && threads == 0;
    if (background)
      for (unsigned t = 0; t < threads; ++t)
        threads_.emplace_back ([this] { run (); });
  }

  ScanPrefetcher::~ScanPrefetcher ()
  {
    {
      std::lock_guard<std::mutex> lock (m_);
      stop_ = true;
    }
    changed_.notify_all ();
    for (auto &t : threads_)
      t.join ();
  }

  namespace
  {
    // The scan's points moved to the world frame, and what \a prepare makes of them.
    void
    finishItem (ScanPrefetcher::Item &item, bool points_in_world, const Eigen::Vector3d &origin,
                const ScanPrefetcher::Prepare &prepare)
    {
      item.kind = ScanPrefetcher::Item::Kind::Scan;
      // The pipeline needs the points only in the world frame: transformed in place, they cost
      // no second cloud per scan.
      item.world = std::move (item.scan.points);
      item.scan.points = item.world;
      toWorldFrame (item.scan, points_in_world, *item.world, origin);
      item.scan.points.reset ();
      if (prepare)
        item.prepared = prepare (*item.world);
    }
  }

  ScanPrefetcher::Item
  ScanPrefetcher::readOne (bool &last)
  {
    const std::size_t i = reader_.position ();
    if (i >= reader_.size ())
    {
      last = true;
      Item end;
      end.position = i;
      return end;
    }
    Item item = readAt (i, buffer_, last);
    if (item.position > i)
      reader_.skip ();  // past a scan read, or a bad file skipped over
    return item;
  }

  ScanPrefetcher::Item
  ScanPrefetcher::readAt (std::size_t i, std::string &buffer, bool &last)
  {
    // As readOne() on a reader at position i: a skipped bad file moves past i, one that ends the
    // items does not.
    Item item;
    last = false;
    item.position = i + 1;
    try
    {
      lend (item.scan, pools_);
      reader_.read (i, item.scan, buffer);
      // Driven, the reading thread prepares only when it has nothing else to do (readAhead()).
      finishItem (item, points_in_world_, origin_, driven_ ? Prepare () : prepare_);
    }
    catch (const InputError &)
    {
      item = Item ();
      item.kind = Item::Kind::Bad;
      item.error = std::current_exception ();
      last = !skip_bad_;
      item.position = last ? i : i + 1;
    }
    catch (...)
    {
      item = Item ();
      item.kind = Item::Kind::Bad;
      item.error = std::current_exception ();
      last = true;
      item.position = i;
    }
    return item;
  }

  void
  ScanPrefetcher::readClaimed (std::size_t i, std::string &buffer)
  {
    bool last = true;
    std::unique_ptr<Item> item;
    try
    {
      item = std::make_unique<Item> (readAt (i, buffer, last));
    }
    catch (...)
    {
      // readAt() catches what reading throws; this is the item's own allocation. The slot must
      // still be filled, or next() would wait for it forever.
      item = std::make_unique<Item> ();
      item->kind = Item::Kind::Bad;
      item->error = std::current_exception ();
      item->position = i;
      last = true;
    }
    {
      std::lock_guard<std::mutex> lock (m_);
      if (i >= deliver_ && i < end_)
      {
        slots_[i - deliver_].item = std::move (item);
        slots_[i - deliver_].last = last;
        if (last)
          end_ = i + 1;  // nothing after it is read or handed over
      }
    }
    changed_.notify_all ();
  }

  void
  ScanPrefetcher::run ()
  {
    std::string buffer;  // this thread's file buffer, kept from scan to scan
    for (;;)
    {
      std::size_t i;
      {
        std::unique_lock<std::mutex> lock (m_);
        changed_.wait (lock, [this] { return stop_ || claim_ >= end_ || claim_ < deliver_ + depth_; });
        if (stop_ || claim_ >= end_)
          return;
        i = claim_++;
        slots_.resize (std::max (slots_.size (), i - deliver_ + 1));
      }
      readClaimed (i, buffer);
    }
  }

  bool
  ScanPrefetcher::readAhead ()
  {
    return readAhead (depth_) || prepareAhead ();
  }

  bool
  ScanPrefetcher::readAhead (std::size_t upto)
  {
    std::size_t i;
    {
      std::lock_guard<std::mutex> lock (m_);
      if (!driven_ || stop_ || claim_ >= end_ || claim_ >= deliver_ + std::min (upto, depth_))
        return false;
      i = claim_++;
      slots_.resize (std::max (slots_.size (), i - deliver_ + 1));
    }
    readClaimed (i, buffer_);  // one caller thread at a time reads through this buffer
    return true;
  }

  bool
  ScanPrefetcher::prepareAhead ()
  {
    // The newest scan read without it. The oldest is the one next() hands over soonest, and a
    // next() that finds it being prepared waits (measured: 34-55 ms of a 0.3 s run, simulated
    // scans). next() does not hand a slot over while it is being prepared, so the slot stays put.
    Slot *todo = nullptr;
    {
      std::lock_guard<std::mutex> lock (m_);
      if (!driven_ || stop_ || !prepare_)
        return false;
      for (auto it = slots_.rbegin (); it != slots_.rend (); ++it)
        if (it->item && !it->preparing && it->item->kind == Item::Kind::Scan && !it->item->prepared)
        {
          todo = &*it;
          break;
        }
      if (!todo)
        return false;
      todo->preparing = true;
    }
    std::shared_ptr<const void> prepared;
    try
    {
      prepared = prepare_ (*todo->item->world);
    }
    catch (...)
    {
      // Left unprepared: its user derives the same structures itself.
    }
    {
      std::lock_guard<std::mutex> lock (m_);
      todo->item->prepared = std::move (prepared);
      todo->preparing = false;
    }
    changed_.notify_all ();
    return true;
  }

  ScanPrefetcher::Item
  ScanPrefetcher::next ()
  {
    if (threads_.empty () && !driven_)
    {
      if (done_)
        return Item ();
      return readOne (done_);
    }
    std::unique_lock<std::mutex> lock (m_);
    changed_.wait (lock, [this] {
      return deliver_ >= end_ || (!slots_.empty () && slots_.front ().item && !slots_.front ().preparing);
    });
    if (deliver_ >= end_)
    {
      done_ = true;
      return Item ();
    }
    Item item = std::move (*slots_.front ().item);
    slots_.pop_front ();
    ++deliver_;
    lock.unlock ();
    changed_.notify_all ();
    if (on_room_)
      on_room_ ();
    return item;
  }
}
