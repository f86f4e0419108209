#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>

#include <pcl/point_cloud.h>

#include <arcfilter/point_types.h>
#include <arcfilter/sequence_reader.h>

namespace arcfilter
{
  /** \brief The read end of the pipeline: a SequenceReader's scans, in order, each with its
    * world-frame cloud, optionally read ahead by a thread of its own.
    *
    * Reading and parsing a scan and moving it to the world frame need nothing from the scans
    * before it, so with \a background they overlap the filtering of the previous scan; the items,
    * their order and every bad file are the same either way. A bad file is handed over as an
    * item that carries the reader's exception: with \a skip_bad an InputError is skipped over
    * and reading goes on; any other error (or any error without \a skip_bad) ends the items.
    */
  class ScanPrefetcher
  {
    public:
      struct Item
      {
        enum class Kind { Scan, Bad, End };
        Kind kind = Kind::End;
        Scan scan;                               ///< its points moved to \a world (scan.points is null)
        pcl::PointCloud<PointXYZIL>::Ptr world;  ///< the scan in the world frame
        std::exception_ptr error;                ///< Bad: what the reader threw
        std::size_t position = 0;                ///< reader position after this item
        std::shared_ptr<const void> prepared;    ///< what \a prepare made of \a world, if set
      };
      /** Work on a scan's world cloud that needs no other scan (a filter's per-scan structures). */
      using Prepare = std::function<std::shared_ptr<const void> (const pcl::PointCloud<PointXYZIL> &)>;

      /** \brief Items of \a reader; \a depth scans at most are read ahead. \a prepare, if set,
        * runs on each scan's world cloud on the reading side, so with \a background it too
        * overlaps the filtering of the previous scan.
        */
      ScanPrefetcher (SequenceReader &reader, bool points_in_world, bool skip_bad, bool background,
                      std::size_t depth = 2, Prepare prepare = Prepare ());
      ~ScanPrefetcher ();
      ScanPrefetcher (const ScanPrefetcher &) = delete;
      ScanPrefetcher &operator= (const ScanPrefetcher &) = delete;

      /** \brief The next item; after an End (or a Bad that ends them) only End. */
      Item next ();

    private:
      // The next item; \a last: nothing follows it (the end, or a bad file that stops the run).
      Item readOne (bool &last);
      void run ();

      SequenceReader &reader_;
      const bool points_in_world_, skip_bad_;
      const std::size_t depth_;
      const Prepare prepare_;
      bool done_ = false;  // the item that ends the sequence was produced
      std::mutex m_;
      std::condition_variable changed_;
      std::deque<std::pair<Item, bool> > queue_;  // items read ahead, each with readOne's last
      bool stop_ = false;
      std::thread thread_;
  };
}
