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
#include <vector>

#include <pcl/point_cloud.h>

#include <arcfilter/point_types.h>
#include <arcfilter/io/sequence_reader.h>

namespace arcfilter
{
  /** \brief The read end of the pipeline: a SequenceReader's scans, in order, each with its
    * world-frame cloud, optionally read ahead by threads of its own.
    *
    * Reading and parsing a scan and moving it to the world frame need nothing from the scans
    * before it, so with \a background they overlap the filtering of the previous scan, and with
    * more than one reading thread several scans are read at once; the items, their order and
    * every bad file are the same either way. A bad file is handed over as an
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

      /** \brief Items of \a reader, from its position on; \a depth scans at most are read ahead,
        * by \a threads threads when \a background. \a prepare, if set, runs on each scan's world
        * cloud on the reading side (on several scans at once with several threads), so with
        * \a background it too overlaps the filtering of the previous scan. With \a background
        * and \a threads = 0 the reading is done by another thread of the caller's through
        * readAhead(). World clouds are in the local frame world - \a origin (see toWorldFrame()).
        */
      ScanPrefetcher (SequenceReader &reader, bool points_in_world, bool skip_bad, bool background,
                      std::size_t depth = 2, Prepare prepare = Prepare (), unsigned threads = 1,
                      const Eigen::Vector3d &origin = Eigen::Vector3d::Zero ());
      ~ScanPrefetcher ();
      ScanPrefetcher (const ScanPrefetcher &) = delete;
      ScanPrefetcher &operator= (const ScanPrefetcher &) = delete;

      /** \brief The next item; after an End (or a Bad that ends them) only End. */
      Item next ();

      /** \brief With threads = 0: read one scan ahead if there is room, else run prepare on the
        * newest scan read ahead without it (a scan handed over unprepared is left to its user);
        * false when there was nothing to do. One thread at a time.
        */
      bool readAhead ();
      /** \brief With threads = 0: read one scan ahead if fewer than \a upto (and the depth) are;
        * no prepare. False when there was nothing to do. One thread at a time, as readAhead().
        */
      bool readAhead (std::size_t upto);
      /** \brief With threads = 0: called (outside any lock) each time next() makes room. */
      void setOnRoom (std::function<void ()> on_room) { on_room_ = std::move (on_room); }

    private:
      // The next item; \a last: nothing follows it (the end, or a bad file that stops the run).
      Item readOne (bool &last);
      // Scan i as an item, whatever the reader's position; \a last as readOne's.
      Item readAt (std::size_t i, std::string &buffer, bool &last);
      // Read the claimed scan i into its slot.
      void readClaimed (std::size_t i, std::string &buffer);
      // Driven: run prepare on the newest scan read ahead without it; false when there is none.
      bool prepareAhead ();
      void run ();

      SequenceReader &reader_;
      const bool points_in_world_, skip_bad_;
      const Eigen::Vector3d origin_;
      const std::size_t depth_;
      const Prepare prepare_;
      std::shared_ptr<void> pools_;  // the clouds and blobs handed out, recycled (recycling_pool.h)
      bool done_ = false;  // the item that ends the sequence was produced (or handed over)
      std::mutex m_;
      std::condition_variable changed_;
      // Read ahead: slot k holds scan deliver_ + k once read, with readAt's last.
      struct Slot
      {
        std::unique_ptr<Item> item;
        bool last = false;       // readAt's last
        bool preparing = false;  // readAhead() runs prepare on it: not handed over yet
      };
      std::deque<Slot> slots_;
      bool driven_ = false;  // read by readAhead(), on a thread of the caller's
      std::string buffer_;  // the file buffer of readOne() and readAhead() (one thread each)
      std::function<void ()> on_room_;
      std::size_t claim_ = 0, deliver_ = 0;  // the next scan to read, and to hand over
      std::size_t end_ = 0;                  // no scan at or after it is handed over
      bool stop_ = false;
      std::vector<std::thread> threads_;
  };
}
