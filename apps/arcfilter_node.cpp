// arcfilter_node: the filter live on a ROS 1 PointCloud2 topic, as pcd_filter runs it on a bag.
#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>
#include <arcfilter/map/octomap_batch_sink.h>
#include <arcfilter/map/octomap_io.h>
#include <arcfilter/filters/sensor_geometry.h>
#include <arcfilter/pipeline/pipeline.h>
#include <arcfilter/ros/point_cloud2.h>
#include <arcfilter/ros/tf_frames.h>
#include <arcfilter/version.h>

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <pcl/console/print.h>

#include "cli.h"
#include "filter_options.h"

namespace
{
  std::atomic<bool> g_stop{false};

  void
  onSignal (int)
  {
    g_stop.store (true);
  }

  using Clock = std::chrono::steady_clock;

  double
  msSince (Clock::time_point t0)
  {
    return std::chrono::duration<double, std::milli> (Clock::now () - t0).count ();
  }

  /** Whether a throttled message is due (at most one per \a period s, on the steady clock: ROS's
    * own throttle follows ros::Time, which stands still under /use_sim_time without a /clock). */
  bool
  due (Clock::time_point &last, double period = 5.0)
  {
    const auto now = Clock::now ();
    if (last != Clock::time_point () && std::chrono::duration<double> (now - last).count () < period)
      return false;
    last = now;
    return true;
  }

  /** The private parameter of option \a name: "--ratf-weak-k" is ~ratf_weak_k. */
  std::string
  parameterOf (const std::string &name)
  {
    std::string p = name.substr (name.find_first_not_of ('-'));
    for (auto &c : p)
      if (c == '-')
        c = '_';
    return p;
  }

  /** \a v as the text of an option value; false when it is of no kind an option takes. */
  bool
  optionText (XmlRpc::XmlRpcValue &v, std::string &text)
  {
    char buf[64];
    switch (v.getType ())
    {
      case XmlRpc::XmlRpcValue::TypeString:
        text = static_cast<std::string &> (v);
        return true;
      case XmlRpc::XmlRpcValue::TypeInt:
        text = std::to_string (static_cast<int> (v));
        return true;
      case XmlRpc::XmlRpcValue::TypeDouble:
        // The fewest digits that read back as the same double: 1.1, not 1.1000000000000001.
        for (int digits = 1; digits <= 17; ++digits)
        {
          std::snprintf (buf, sizeof buf, "%.*g", digits, static_cast<double> (v));
          if (std::strtod (buf, nullptr) == static_cast<double> (v))
            break;
        }
        text = buf;
        return true;
      default:
        return false;
    }
  }

  class ArcFilterNode
  {
    public:
      struct Options
      {
        arcfilter::PipelineConfig cfg;
        std::string world_frame;  // empty: the root of the tf tree above the clouds' frame
        double tf_timeout = 0.5;  // s of wall time a cloud waits for its transform
        int queue_size = 10;      // clouds held, at most: in the subscription, and waiting for their transform
      };

      ArcFilterNode (const Options &o) : o_ (o), tf_listener_ (tf_)
      {
        filter_ = arcfilter::makeFilter (o_.cfg.filter);
        tprf_ = dynamic_cast<arcfilter::TemporalProbabilisticRadiusFilter<arcfilter::PointXYZIL> *> (filter_.get ());
        sink_ = arcfilter::makeMapSink (o_.cfg);
        world_frame_ = o_.world_frame;
        filtered_ = nh_.advertise<sensor_msgs::PointCloud2> ("filtered", 10);
        removed_ = nh_.advertise<sensor_msgs::PointCloud2> ("removed", 10);
        input_ = nh_.subscribe ("input", o_.queue_size, &ArcFilterNode::onCloud, this, ros::TransportHints ().tcpNoDelay ());
        save_ = private_.advertiseService ("save_map", &ArcFilterNode::onSaveMap, this);
        // A cloud whose transform is late is retried from here, one scan's work per call; it runs
        // only while clouds wait.
        retry_ = nh_.createWallTimer (ros::WallDuration (0.005), [this] (const ros::WallTimerEvent &) { processOne (); },
                                      false, false);
        ROS_INFO ("arcfilter_node: %s filter on %s, publishing %s and %s%s", o_.cfg.filter.type.c_str (),
                  input_.getTopic ().c_str (), filtered_.getTopic ().c_str (), removed_.getTopic ().c_str (),
                  o_.cfg.world_frame ? " (clouds in the world frame)" : "");
      }

      /** The clouds still waiting get their transform if it is there, then the map is written.
        * Returns false when the map could not be written. */
      bool
      shutdown ()
      {
        while (!pending_.empty ())
          if (!processOne (true))
            break;
        // From the first cloud to the last: start-up and the final map write are not costs per cloud.
        const double cpu_ms = scans_ > 0 ? cpuMs () - first_cpu_ms_ : 0.0;
        if (tprf_ && o_.cfg.filter.batch && tprf_->flushBatch ())
          publishReleased ();
        sink_->flush ();
        std::string error;
        const bool map_ok = o_.cfg.map_path.empty () || scans_ == 0 || saveMap (error);
        if (!map_ok)
          ROS_ERROR ("arcfilter_node: %s", error.c_str ());
        if (!o_.cfg.map_path.empty () && scans_ == 0)
          ROS_WARN ("arcfilter_node: no cloud was filtered: no map written to %s", o_.cfg.map_path.c_str ());
        const double n = scans_ ? static_cast<double> (scans_) : 1.0;
        ROS_INFO ("arcfilter_node: %zu clouds filtered, %zu dropped (%zu without a transform); %llu points in, %llu kept; "
                  "per cloud: filter %.3f ms, map %.3f ms, the node's own work %.3f ms; process CPU time %.3f ms (all threads)",
                  scans_, dropped_, dropped_tf_, static_cast<unsigned long long> (points_in_),
                  static_cast<unsigned long long> (points_kept_), filter_ms_ / n, map_ms_ / n, own_ms_ / n, cpu_ms / n);
        return map_ok;
      }

      bool failed () const { return !fatal_.empty (); }

      static double
      cpuMs ()
      {
        struct rusage ru;
        if (::getrusage (RUSAGE_SELF, &ru) != 0)
          return 0.0;
        return 1e3 * static_cast<double> (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
               1e-3 * static_cast<double> (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
      }
      const std::string &failure () const { return fatal_; }

    private:
      struct Pending
      {
        sensor_msgs::PointCloud2::ConstPtr msg;
        Clock::time_point arrived;
      };

      void
      onCloud (const sensor_msgs::PointCloud2::ConstPtr &msg)
      {
        pending_.push_back ({msg, Clock::now ()});
        if (pending_.size () > static_cast<std::size_t> (o_.queue_size))
        {
          ++dropped_;
          if (due (warned_queue_))
            ROS_WARN ("arcfilter_node: more than %d clouds wait for their transform: the oldest (stamp %.9f) is dropped",
                      o_.queue_size, pending_.front ().msg->header.stamp.toSec ());
          pending_.pop_front ();
        }
        processOne ();
      }

      /** processOne(), with the retry timer running exactly while clouds wait. */
      bool
      processOne (bool last = false)
      {
        bool done = true;
        try
        {
          done = processHead (last);
        }
        catch (const std::exception &e)  // roscpp does not catch what a callback throws
        {
          fatal_ = e.what ();
        }
        if (pending_.empty () || failed ())
          retry_.stop ();
        else
          retry_.start ();
        return done;
      }

      /** The oldest waiting cloud, filtered and published if its transform is there (or dropped
        * when it waited too long, or \a last). Returns whether a cloud left the queue. */
      bool
      processHead (bool last)
      {
        if (pending_.empty () || failed ())
          return false;
        const auto t0 = Clock::now ();
        const double map_before = map_ms_;
        const sensor_msgs::PointCloud2 &msg = *pending_.front ().msg;
        const std::string frame = arcfilter::tfFrame (msg.header.frame_id);
        Eigen::Vector3d origin = Eigen::Vector3d::Zero ();
        Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity ();
        if (!o_.cfg.world_frame)
        {
          if (o_.world_frame.empty ())
          {
            // The root of the tree above the clouds' frame, once the tree reaches one. A tree that
            // later grows above it (a static mount published before the odometry) would place the
            // rest of the run in another frame: that stops the node rather than mixing frames.
            const std::string f = arcfilter::tfRoot (tf_, frame);
            if (f != frame && world_frame_.empty ())
            {
              world_frame_ = f;
              ROS_INFO ("arcfilter_node: poses are looked up in %s (the root of the tf tree above %s)", f.c_str (),
                        frame.c_str ());
            }
            else if (f != frame && f != world_frame_)
            {
              fatal_ = "the root of the tf tree above " + frame + " is now " + f + ", and the " + std::to_string (scans_) +
                       " clouds before were placed in " + world_frame_ + ": set ~world_frame (e.g. _world_frame:=" + f + ")";
              return true;
            }
          }
          std::string why;
          if (world_frame_.empty () || !tf_.canTransform (world_frame_, frame, msg.header.stamp, &why))
          {
            if (!last && std::chrono::duration<double> (Clock::now () - pending_.front ().arrived).count () < o_.tf_timeout)
              return false;
            if (frame.empty ())
              why = "the cloud has no header.frame_id";
            else if (world_frame_.empty ())
              why = "no tf tree above " + frame + " yet";
            why = arcfilter::firstLine (why);
            ++dropped_;
            ++dropped_tf_;
            if (due (warned_tf_))
            {
              char waited[64];
              std::snprintf (waited, sizeof waited, last ? "at shutdown" : "within %.2f s", o_.tf_timeout);
              ROS_WARN ("arcfilter_node: cloud at %.9f dropped: no transform from %s to %s %s: %s (%zu dropped so far)",
                        msg.header.stamp.toSec (), frame.c_str (), world_frame_.empty () ? "the world frame" : world_frame_.c_str (),
                        waited, why.c_str (), dropped_);
            }
            pending_.pop_front ();
            return true;
          }
          try
          {
            arcfilter::fromTransform (tf_.lookupTransform (world_frame_, frame, msg.header.stamp), origin, orientation);
          }
          catch (const tf2::TransformException &e)
          {
            if (due (warned_tf_))
              ROS_WARN ("arcfilter_node: cloud at %.9f dropped: %s", msg.header.stamp.toSec (), e.what ());
            ++dropped_;
            pending_.pop_front ();
            return true;
          }
        }
        const auto held = pending_.front ().msg;
        pending_.pop_front ();

        // The message's layout as it is, read as pcd_filter reads a bag's cloud.
        auto scan = std::make_shared<arcfilter::Scan> ();
        char name[64];
        std::snprintf (name, sizeof name, "%06zu.pcd", received_++);
        const std::filesystem::path file = std::filesystem::path (input_.getTopic ()) / name;
        auto world = std::make_shared<pcl::PointCloud<arcfilter::PointXYZIL>> ();
        try
        {
          sensor_msgs::PointCloud2 copy = *held;  // the message stays whole for publishing its subsets
          arcfilter::toScan (copy, file, origin, orientation, *scan);
          if (arcfilter::filterNeedsIntensity (o_.cfg.filter) && !scan->has_intensity)
          {
            fatal_ = "the " + o_.cfg.filter.type + " filter needs an 'intensity' field, and the clouds on " +
                     input_.getTopic () + " have none";
            return true;
          }
          if (!origin_)
          {
            first_cpu_ms_ = cpuMs ();
            origin_ = arcfilter::localOrigin (*scan, o_.cfg.world_frame);
            if (!o_.cfg.map_path.empty ())
              try
              {
                arcfilter::writeMapOrigin (o_.cfg.map_path, *origin_);
              }
              catch (const std::exception &e)
              {
                fatal_ = e.what ();
                return true;
              }
          }
          // The sensor's steps and axis, for what the parameters did not give: from the first cloud
          // with returns enough to measure, among the first 20 (as pcd_filter).
          if (geometry_tries_ < 20 && arcfilter::needsSensorGeometry (o_.cfg.filter))
          {
            arcfilter::SensorGeometry g;
            arcfilter::FilterConfig trial = o_.cfg.filter;
            const std::string use = arcfilter::applySensorGeometry (*scan, o_.cfg.world_frame, *origin_, trial, g);
            if (g.measured || ++geometry_tries_ == 20)
            {
              geometry_tries_ = 20;
              if (g.measured)  // and looked at again as the clouds go on (as pcd_filter)
                watch_.emplace (o_.cfg.filter, g, received_ - 1, scan->points->size () - scan->non_finite);
              o_.cfg.filter = trial;
              filter_ = arcfilter::makeFilter (o_.cfg.filter);
              ROS_INFO ("arcfilter_node: sensor: azimuth step %g deg, ring spacing %g deg (%s)",
                        o_.cfg.filter.azimuth_resolution_deg, o_.cfg.filter.elevation_step_deg, use.c_str ());
            }
          }
          arcfilter::toWorldFrame (*scan, o_.cfg.world_frame, *world, *origin_);
          arcfilter::FilterConfig next;
          arcfilter::SensorGeometry g;
          if (watch_ && watch_->look (received_ - 1, *world, world->size () - scan->non_finite, next, g))
          {
            arcfilter::takeSensorGeometry (o_.cfg.filter, next);
            arcfilter::setSensorGeometry (*filter_, o_.cfg.filter);
            ROS_INFO ("arcfilter_node: %s", watch_->message (file, o_.cfg.filter).c_str ());
          }
        }
        catch (const std::exception &e)
        {
          ++dropped_;
          if (due (warned_bad_))
            ROS_WARN ("arcfilter_node: cloud at %.9f dropped: %s", held->header.stamp.toSec (), e.what ());
          return true;
        }
        const auto t_filter = Clock::now ();
        pcl::Indices kept;
        arcfilter::filterCloud (filter_.get (), *scan, world, kept);
        const double filter_ms = msSince (t_filter);
        filter_ms_ += filter_ms;
        ++scans_;
        points_in_ += world->size ();
        if (tprf_ && o_.cfg.filter.batch)
        {
          held_.push_back ({held, world});
          if (tprf_->isReleased ())
            publishReleased ();
        }
        else
          publish (*held, *world, kept);
        own_ms_ += msSince (t0) - filter_ms - (map_ms_ - map_before);
        return true;
      }

      void
      publishReleased ()
      {
        const auto &released = tprf_->getReleasedIndices ();
        for (std::size_t j = 0; j < released.size () && j < held_.size (); ++j)
          publish (*held_[j].first, *held_[j].second, released[j]);
        held_.clear ();
      }

      void
      publish (const sensor_msgs::PointCloud2 &msg, const pcl::PointCloud<arcfilter::PointXYZIL> &world,
               const pcl::Indices &kept)
      {
        points_kept_ += kept.size ();
        auto out = boost::make_shared<sensor_msgs::PointCloud2> ();
        arcfilter::selectPoints (msg, std::vector<std::size_t> (kept.begin (), kept.end ()), *out, true);
        filtered_.publish (out);
        if (removed_.getNumSubscribers () > 0)
        {
          auto rem = boost::make_shared<sensor_msgs::PointCloud2> ();
          arcfilter::selectPoints (msg, arcfilter::removedPoints (static_cast<std::size_t> (msg.width) * msg.height, kept),
                                   *rem, msg.is_dense);
          removed_.publish (rem);
        }
        const auto t_map = Clock::now ();
        sink_->addScan (world, kept, world.sensor_origin_.head<3> ());
        ++published_;
        if (o_.cfg.map_every > 0 && published_ % o_.cfg.map_every == 0 && !o_.cfg.map_path.empty ())
        {
          std::string error;
          if (!saveMap (error))
            if (due (warned_map_, 60.0))
              ROS_ERROR ("arcfilter_node: %s", error.c_str ());
        }
        map_ms_ += msSince (t_map);
      }

      bool
      saveMap (std::string &error)
      {
        try
        {
          sink_->write (o_.cfg.map_path);
          return true;
        }
        catch (const std::exception &e)
        {
          error = "~map " + o_.cfg.map_path + ": " + e.what ();
          return false;
        }
      }

      bool
      onSaveMap (std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res)
      {
        if (o_.cfg.map_path.empty ())
        {
          res.success = false;
          res.message = "no ~map parameter: the node keeps no map file";
          return true;
        }
        std::string error;
        res.success = saveMap (error);
        res.message = res.success ? o_.cfg.map_path : error;
        return true;
      }

      Options o_;
      ros::NodeHandle nh_, private_{"~"};
      tf2_ros::Buffer tf_;
      tf2_ros::TransformListener tf_listener_;
      ros::Subscriber input_;
      ros::Publisher filtered_, removed_;
      ros::ServiceServer save_;
      ros::WallTimer retry_;
      pcl::FilterIndices<arcfilter::PointXYZIL>::Ptr filter_;
      arcfilter::TemporalProbabilisticRadiusFilter<arcfilter::PointXYZIL> *tprf_ = nullptr;
      std::unique_ptr<arcfilter::OctoMapBatchSink> sink_;
      std::string world_frame_;
      std::optional<Eigen::Vector3d> origin_;
      int geometry_tries_ = 0;
      std::optional<arcfilter::SamplingWatch> watch_;
      std::deque<Pending> pending_;
      std::vector<std::pair<sensor_msgs::PointCloud2::ConstPtr, pcl::PointCloud<arcfilter::PointXYZIL>::Ptr>> held_;
      std::string fatal_;
      std::size_t received_ = 0, scans_ = 0, published_ = 0, dropped_ = 0, dropped_tf_ = 0;
      std::uint64_t points_in_ = 0, points_kept_ = 0;
      double filter_ms_ = 0.0, map_ms_ = 0.0, own_ms_ = 0.0, first_cpu_ms_ = 0.0;
      Clock::time_point warned_queue_, warned_tf_, warned_bad_, warned_map_;
  };
}

int
main (int argc, char **argv)
{
  // Takes the ROS arguments (remappings, __name, _param:=value) out of argv.
  ros::init (argc, argv, "arcfilter_node", ros::init_options::NoSigintHandler);

  ArcFilterNode::Options o;
  std::string frame = "sensor";
  double scan_rate = 10.0;
  int threads = 1;
  arcfilter_apps::FilterOptionLists lists;
  CLI::App app{"Filter transient arc noise out of a live ROS 1 PointCloud2 topic, as pcd_filter filters a bag.\n"
               "Each cloud is placed by tf at its stamp (waiting at most --tf-timeout for the transform), judged by\n"
               "the chosen filter and published with only its kept points: same header, fields and point layout.\n"
               "\n"
               "Topics (remap them: input:=/velodyne_points):\n"
               "  input     sensor_msgs/PointCloud2, subscribed\n"
               "  filtered  sensor_msgs/PointCloud2, the kept points of each input cloud\n"
               "  removed   sensor_msgs/PointCloud2, the removed points (made only while someone subscribes)\n"
               "Service:\n"
               "  ~save_map std_srvs/Trigger, writes the map to ~map now\n"
               "\n"
               "Parameters: every option below is the private parameter of its name with '_' for '-'\n"
               "(--ratf-tau-persist is ~ratf_tau_persist; a list such as ~ratf_without takes a list; a flag\n"
               "takes true), set in a launch file or as _filter:=tprf on the command line. /use_sim_time is\n"
               "honoured (rosbag play --clock). SIGINT writes the map and exits 0.",
               "arcfilter_node"};
  app.option_defaults ()->always_capture_default ();
  app.set_version_flag ("--version", std::string ("arcfilter_node (arcfilter) ") + ARCFILTER_VERSION);
  arcfilter_apps::addFilterOptions (app, o.cfg, lists);
  app.add_option ("--world-frame", o.world_frame, "The tf frame poses are looked up in (default: the root of the tf tree above the clouds' frame)");
  app.add_option ("--frame", frame, "Frame of the points: sensor (placed by tf) or world (already in the world frame: no tf)")
    ->check (CLI::IsMember ({"sensor", "world"}))->capture_default_str ();
  app.add_option ("--tf-timeout", o.tf_timeout, "Wall time a cloud waits for its transform before it is dropped, s")
    ->check (arcfilter_apps::Within (1e-3, 1e6))->capture_default_str ();
  app.add_option ("--queue-size", o.queue_size, "Clouds held, at most, in the subscription and waiting for their transform (beyond it the oldest is dropped)")
    ->check (CLI::Range (1, 10000))->capture_default_str ();
  app.add_option ("--scan-rate", scan_rate, "Scan rate, Hz")->check (arcfilter_apps::Positive ())->capture_default_str ();
  app.add_option ("--threads", threads, "Threads of the TPRF/ROR searches")->check (CLI::Range (1, 256))->capture_default_str ();
  app.add_option ("--map", o.cfg.map_path, "Write the OctoMap here (.bt or .ot) at shutdown and on ~save_map");
  app.add_option ("--map-every", o.cfg.map_every, "Also write the map every N clouds (0: only at shutdown and on ~save_map)")->capture_default_str ();

  // The command line first: --help and --version need no master.
  std::vector<std::string> args (argv + 1, argv + argc);
  const bool help = std::find_if (args.begin (), args.end (), [] (const std::string &a) {
                      return a == "-h" || a == "--help" || a == "--version";
                    }) != args.end ();
  if (help)
  {
    const int rc = arcfilter_apps::parse (app, args);
    return rc < 0 ? 0 : rc;
  }

  // Then the private parameters, each as its option; one given both ways is refused.
  std::set<std::string> known;
  for (const CLI::Option *opt : app.get_options ())
    if (!opt->get_lnames ().empty ())
      known.insert (parameterOf ("--" + opt->get_lnames ().front ()));
  ros::NodeHandle private_nh ("~");
  std::vector<std::string> names;
  ros::param::getParamNames (names);
  const std::string ns = private_nh.getNamespace () + "/";
  for (const auto &full : names)
  {
    if (full.rfind (ns, 0) != 0)
      continue;
    const std::string p = full.substr (ns.size ());
    if (p.find ('/') != std::string::npos)
      continue;
    if (!known.count (p))
      return arcfilter_apps::usageError (app, "~" + p + " is not a parameter of arcfilter_node");
  }
  for (const CLI::Option *opt : app.get_options ())
  {
    if (opt->get_lnames ().empty ())
      continue;
    const std::string option = "--" + opt->get_lnames ().front (), p = parameterOf (option);
    if (option == "--help" || option == "--version")
      continue;
    XmlRpc::XmlRpcValue v;
    if (!private_nh.getParam (p, v))
      continue;
    for (const auto &a : args)
      if (a == option || a.rfind (option + "=", 0) == 0)
        return arcfilter_apps::usageError (app, option + " is given both on the command line and as ~" + p);
    std::vector<XmlRpc::XmlRpcValue> values;
    if (v.getType () == XmlRpc::XmlRpcValue::TypeArray)
      for (int i = 0; i < v.size (); ++i)
        values.push_back (v[i]);
    else
      values.push_back (v);
    for (auto &x : values)
    {
      std::string text;
      if (x.getType () == XmlRpc::XmlRpcValue::TypeBoolean)
      {
        if (opt->get_expected_min () != 0)
          return arcfilter_apps::usageError (app, "~" + p + ": true/false is no value for " + option);
        if (static_cast<bool> (x))
          args.push_back (option);
      }
      else if (optionText (x, text))
      {
        if (opt->get_expected_min () == 0)
          return arcfilter_apps::usageError (app, "~" + p + " is a flag: set it to true or false (a boolean)");
        // _ratf_without:="[weak, reach]" on a command line arrives as one string.
        std::vector<std::string> items;
        if (text.size () >= 2 && text.front () == '[' && text.back () == ']')
        {
          std::string item;
          std::istringstream list (text.substr (1, text.size () - 2));
          while (std::getline (list, item, ','))
          {
            const auto a = item.find_first_not_of (" \t"), b = item.find_last_not_of (" \t");
            if (a != std::string::npos)
              items.push_back (item.substr (a, b - a + 1));
          }
        }
        else
          items.push_back (text);
        for (const auto &item : items)
          args.push_back (option + "=" + item);
      }
      else
        return arcfilter_apps::usageError (app, "~" + p + ": a value of no kind " + option + " takes");
    }
  }
  {
    const int rc = arcfilter_apps::parse (app, args);
    if (rc >= 0)
      return rc;
  }
  {
    const std::string refused = arcfilter_apps::finishFilterOptions (app, o.cfg, lists);
    if (!refused.empty ())
      return arcfilter_apps::usageError (app, refused);
  }
  o.cfg.world_frame = frame == "world";
  if (o.cfg.world_frame && !o.world_frame.empty ())
    return arcfilter_apps::usageError (app, "--world-frame does nothing with --frame world: no transform is looked up");
  o.cfg.filter.scan_rate = scan_rate;
  o.cfg.filter.threads = static_cast<unsigned> (threads);

  pcl::console::setVerbosityLevel (pcl::console::L_ALWAYS);
  std::signal (SIGINT, onSignal);
  std::signal (SIGTERM, onSignal);
  try
  {
    ArcFilterNode node (o);
    ros::CallbackQueue *queue = ros::getGlobalCallbackQueue ();
    while (!g_stop.load () && ros::ok () && !node.failed ())
      queue->callAvailable (ros::WallDuration (0.05));
    // The clouds already received are judged too, for a second at most.
    const auto deadline = Clock::now () + std::chrono::seconds (1);
    while (!node.failed () && !queue->isEmpty () && Clock::now () < deadline)
      queue->callAvailable (ros::WallDuration (0.01));
    const bool map_ok = node.shutdown ();
    ros::WallDuration (0.2).sleep ();  // the last clouds leave before the connections close
    if (node.failed ())
    {
      std::fprintf (stderr, "arcfilter_node: error: %s\n", arcfilter_apps::printable (node.failure ()).c_str ());
      ros::shutdown ();
      return 1;
    }
    if (!map_ok)
    {
      ros::shutdown ();
      return 1;
    }
  }
  catch (const std::exception &e)
  {
    std::fprintf (stderr, "arcfilter_node: error: %s\n", arcfilter_apps::printable (e.what ()).c_str ());
    ros::shutdown ();
    return 1;
  }
  ros::shutdown ();
  return 0;
}
