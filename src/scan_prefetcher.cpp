#include <arcfilter/scan_prefetcher.h>

#include <algorithm>

namespace arcfilter
{
  ScanPrefetcher::ScanPrefetcher (SequenceReader &reader, bool points_in_world, bool skip_bad, bool background,
                                  std::size_t depth, Prepare prepare)
    : reader_ (reader), points_in_world_ (points_in_world), skip_bad_ (skip_bad), depth_ (std::max<std::size_t> (depth, 1)),
      prepare_ (std::move (prepare))
  {
    if (background)
      thread_ = std::thread ([this] { run (); });
  }

  ScanPrefetcher::~ScanPrefetcher ()
  {
    if (!thread_.joinable ())
      return;
    {
      std::lock_guard<std::mutex> lock (m_);
      stop_ = true;
    }
    changed_.notify_all ();
    thread_.join ();
  }

  ScanPrefetcher::Item
  ScanPrefetcher::readOne (bool &last)
  {
    Item item;
    last = false;
    try
    {
      if (reader_.next (item.scan))
      {
        item.kind = Item::Kind::Scan;
        // The pipeline needs the points only in the world frame: transformed in place, they
        // cost no second cloud per scan.
        item.world = std::move (item.scan.points);
        item.scan.points = item.world;
        toWorldFrame (item.scan, points_in_world_, *item.world);
        item.scan.points.reset ();
        if (prepare_)
          item.prepared = prepare_ (*item.world);
      }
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

  void
  ScanPrefetcher::run ()
  {
    for (;;)
    {
      bool last;
      Item item = readOne (last);
      std::unique_lock<std::mutex> lock (m_);
      changed_.wait (lock, [this] { return stop_ || queue_.size () < depth_; });
      if (stop_)
        return;
      queue_.push_back ({std::move (item), last});
      changed_.notify_all ();
      if (last)
        return;
    }
  }

  ScanPrefetcher::Item
  ScanPrefetcher::next ()
  {
    if (!thread_.joinable ())
    {
      if (done_)
        return Item ();
      return readOne (done_);
    }
    std::unique_lock<std::mutex> lock (m_);
    if (done_ && queue_.empty ())
      return Item ();
    changed_.wait (lock, [this] { return !queue_.empty (); });
    Item item = std::move (queue_.front ().first);
    done_ = queue_.front ().second;
    queue_.pop_front ();
    changed_.notify_all ();
    return item;
  }
}
