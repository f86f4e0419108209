#include <arcfilter/scan_prefetcher.h>

#include <algorithm>

#include "recycling_pool.h"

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
                                  std::size_t depth, Prepare prepare, unsigned threads)
    : reader_ (reader), points_in_world_ (points_in_world), skip_bad_ (skip_bad), depth_ (std::max<std::size_t> (depth, 1)),
      prepare_ (std::move (prepare)), pools_ (std::make_shared<Pools> ()), claim_ (reader.position ()), deliver_ (reader.position ()), end_ (reader.size ())
  {
    if (background)
      for (unsigned t = 0; t < std::max (threads, 1u); ++t)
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
    finishItem (ScanPrefetcher::Item &item, bool points_in_world, const ScanPrefetcher::Prepare &prepare)
    {
      item.kind = ScanPrefetcher::Item::Kind::Scan;
      // The pipeline needs the points only in the world frame: transformed in place, they cost
      // no second cloud per scan.
      item.world = std::move (item.scan.points);
      item.scan.points = item.world;
      toWorldFrame (item.scan, points_in_world, *item.world);
      item.scan.points.reset ();
      if (prepare)
        item.prepared = prepare (*item.world);
    }
  }

  ScanPrefetcher::Item
  ScanPrefetcher::readOne (bool &last)
  {
    Item item;
    last = false;
    try
    {
      lend (item.scan, pools_);
      if (reader_.next (item.scan))
        finishItem (item, points_in_world_, prepare_);
      else
        last = true;
    }
    catch (const InputError &)
    {
      item = Item ();
      item.kind = Item::Kind::Bad;
      item.error = std::current_exception ();
      if (skip_bad_)
        reader_.skip ();
      else
        last = true;
    }
    catch (...)
    {
      item = Item ();
      item.kind = Item::Kind::Bad;
      item.error = std::current_exception ();
      last = true;
    }
    item.position = reader_.position ();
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
      finishItem (item, points_in_world_, prepare_);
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
      bool last;
      auto item = std::make_unique<Item> (readAt (i, buffer, last));
      {
        std::lock_guard<std::mutex> lock (m_);
        if (i >= deliver_ && i < end_)
        {
          slots_[i - deliver_] = {std::move (item), last};
          if (last)
            end_ = i + 1;  // nothing after it is read or handed over
        }
      }
      changed_.notify_all ();
    }
  }

  ScanPrefetcher::Item
  ScanPrefetcher::next ()
  {
    if (threads_.empty ())
    {
      if (done_)
        return Item ();
      return readOne (done_);
    }
    std::unique_lock<std::mutex> lock (m_);
    changed_.wait (lock, [this] { return deliver_ >= end_ || (!slots_.empty () && slots_.front ().first); });
    if (deliver_ >= end_)
    {
      done_ = true;
      return Item ();
    }
    Item item = std::move (*slots_.front ().first);
    slots_.pop_front ();
    ++deliver_;
    lock.unlock ();
    changed_.notify_all ();
    return item;
  }
}
