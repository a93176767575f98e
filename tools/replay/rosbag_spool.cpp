#include "rosbag_spool.hpp"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>

#include <algorithm>
#include <cstdio>
#include <exception>

#include "drivers/linux/pixel_convert.hpp"
#include "drivers/replay/dataset_replay.hpp"
#include "drivers/replay/frame_spool_writer.hpp"
#include "drivers/replay/stamp_pairing.hpp"

namespace swba::tools {
namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kSideName[2] = {"left", "right"};

struct Frame {
  std::int64_t ns;         // header.stamp [ns]
  std::uint64_t sequence;  // position among its topic's messages in the bag
  std::uint64_t image;     // index in the spool
};

std::string WithSlash(const std::string& topic) { return !topic.empty() && topic[0] != '/' ? "/" + topic : topic; }

std::string Seconds(const ros::Time& t) {
  char b[32];
  std::snprintf(b, sizeof(b), "%u.%09u", t.sec, t.nsec);
  return b;
}

// The pixel format of an encoding this replay accepts, or false.
bool FormatOf(const sensor_msgs::Image& m, hal::PixelFormat* format) {
  if (m.encoding == "mono8") {
    *format = hal::PixelFormat::kGrey8;
  } else if (m.encoding == "mono16") {
    *format = m.is_bigendian != 0 ? hal::PixelFormat::kY16Be : hal::PixelFormat::kY16;
  } else {
    return false;
  }
  return true;
}

// Fatal: the topics are absent or not sensor_msgs/Image. Returns "" when both are fine.
std::string CheckConnections(rosbag::Bag& bag, const std::string topics[2]) {
  rosbag::View all(bag);
  std::string listed;
  bool found[2] = {false, false};
  for (const rosbag::ConnectionInfo* c : all.getConnections()) {
    if (listed.find(" " + c->topic + " ") == std::string::npos) listed += " " + c->topic + " ";
    for (int s = 0; s < 2; ++s) {
      if (c->topic != topics[s]) continue;
      found[s] = true;
      const char* md5 = ros::message_traits::MD5Sum<sensor_msgs::Image>::value();
      if (c->datatype != kImageType || c->md5sum != md5) {
        return std::string(kSideName[s]) + " topic " + topics[s] + " has type " + c->datatype + " (md5sum " +
               c->md5sum + "): expected " + kImageType + " (md5sum " + md5 + ")";
      }
    }
  }
  for (int s = 0; s < 2; ++s) {
    if (found[s]) continue;
    std::string names;
    for (std::size_t at = 0; (at = listed.find(' ', at)) != std::string::npos;) {
      const std::size_t end = listed.find(' ', at + 1);
      if (!names.empty()) names += ", ";
      names += listed.substr(at + 1, end - at - 1);
      at = end + 1;
    }
    return std::string(kSideName[s]) + " topic " + topics[s] +
           " is not in the bag (its topics: " + (names.empty() ? "none" : names) + ")";
  }
  return "";
}

// Orders one side by stamp and drops repeated stamps; returns how many were dropped.
std::uint64_t SortSide(std::vector<Frame>* frames) {
  std::stable_sort(frames->begin(), frames->end(), [](const Frame& a, const Frame& b) { return a.ns < b.ns; });
  const std::size_t before = frames->size();
  frames->erase(
      std::unique(frames->begin(), frames->end(), [](const Frame& a, const Frame& b) { return a.ns == b.ns; }),
      frames->end());
  return before - frames->size();
}

class BagReader {
 public:
  BagReader(const RosbagSpoolOptions& o, int fd, RosbagSpoolReport* r) : options_(o), fd_(fd), report_(r) {}

  // The pass over the messages; false with *error for a fatal problem.
  bool ReadAll(rosbag::Bag& bag, const std::string topics[2], std::string* error) {
    rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{topics[0], topics[1]}));
    for (rosbag::View::iterator it = view.begin(); it != view.end(); ++it) {
      const rosbag::MessageInstance& m = *it;
      const int s = m.getTopic() == topics[0] ? 0 : 1;
      RosbagSideReport& side = report_->side[s];
      const std::uint64_t position = side.messages++;
      if (frames_[s].size() >= drivers::DatasetReplay::kMaxFrames) {
        ++side.beyond_capacity;
        continue;
      }
      boost::shared_ptr<sensor_msgs::Image> image;
      try {
        image = m.instantiate<sensor_msgs::Image>();
      } catch (const std::exception& e) {
        Unreadable(s, position, m.getTime(), std::string("unreadable (corrupt chunk?): ") + e.what());
        continue;
      }
      if (!image) {
        Unreadable(s, position, m.getTime(), "not a sensor_msgs/Image");
        continue;
      }
      if (!Add(s, position, m.getTime(), *image, error)) return false;
    }
    return true;
  }

  // Sorts, pairs and writes the pair table.
  bool Finish(std::string* error) {
    for (int s = 0; s < 2; ++s) {
      if (frames_[s].empty()) {
        *error = std::string("no image could be read from the ") + kSideName[s] + " topic " + report_->side[s].topic;
        return false;
      }
      report_->side[s].duplicate_stamps = SortSide(&frames_[s]);
    }
    std::vector<drivers::SpoolPair> pairs;
    pairs.reserve(std::min(frames_[0].size(), frames_[1].size()));
    const drivers::StampPairCounts n = drivers::PairByStamp(
        frames_[0].size(), frames_[1].size(), options_.pair_tolerance_ns,
        [&](std::size_t i) { return frames_[0][i].ns; }, [&](std::size_t j) { return frames_[1][j].ns; },
        [&](std::size_t i, std::size_t j) {
          const Frame& l = frames_[0][i];
          const Frame& r = frames_[1][j];
          pairs.push_back(drivers::SpoolPair{l.ns, r.ns, l.sequence, r.sequence, l.image, r.image});
        });
    report_->pairs = n.pairs;
    report_->side[0].unpaired = n.unpaired_left;
    report_->side[1].unpaired = n.unpaired_right;
    drivers::SpoolHeader counts;
    counts.frames_left = report_->side[0].messages;
    counts.frames_right = report_->side[1].messages;
    counts.unreadable_left = report_->side[0].unreadable;
    counts.unreadable_right = report_->side[1].unreadable;
    counts.unpaired_left = n.unpaired_left;
    counts.unpaired_right = n.unpaired_right;
    const Status st = writer_.Finish(pairs.data(), pairs.size(), counts);
    if (!st.ok()) *error = st.message();
    return st.ok();
  }

 private:
  void Unreadable(int s, std::uint64_t position, const ros::Time& t, const std::string& why) {
    ++report_->side[s].unreadable;
    if (report_->problems.size() >= RosbagSpoolReport::kMaxProblemLines) return;
    report_->problems.push_back(std::string(kSideName[s]) + " " + report_->side[s].topic + ", message " +
                                std::to_string(position) + " (bag time " + Seconds(t) + " s): " + why + "; skipped");
  }

  bool Add(int s, std::uint64_t position, const ros::Time& t, const sensor_msgs::Image& m, std::string* error) {
    RosbagSideReport& side = report_->side[s];
    const std::string where = std::string(kSideName[s]) + " topic " + side.topic + ", message " +
                              std::to_string(position) + " (bag time " + Seconds(t) + " s)";
    hal::PixelFormat format = hal::PixelFormat::kGrey8;
    if (!FormatOf(m, &format)) {
      *error = where + ": encoding '" + m.encoding + "' is not supported (accepted: mono8, mono16)";
      return false;
    }
    if (side.encoding.empty()) side.encoding = m.encoding;
    if (report_->width == 0) {
      const Status st = writer_.Begin(fd_, static_cast<int>(std::min<std::uint32_t>(m.width, 1u << 30)),
                                      static_cast<int>(std::min<std::uint32_t>(m.height, 1u << 30)));
      if (!st.ok()) {
        *error = where + ": " + std::to_string(m.width) + "x" + std::to_string(m.height) + ": " + st.message();
        return false;
      }
      report_->width = static_cast<int>(m.width);
      report_->height = static_cast<int>(m.height);
      grey_.resize(static_cast<std::size_t>(m.width) * m.height);
    }
    if (static_cast<int>(m.width) != report_->width || static_cast<int>(m.height) != report_->height) {
      *error = where + ": " + std::to_string(m.width) + "x" + std::to_string(m.height) +
               " differs from the first image's " + std::to_string(report_->width) + "x" +
               std::to_string(report_->height) + " (one size per replay)";
      return false;
    }
    const MutableImageView view{grey_.data(), report_->width, report_->height, report_->width};
    const Status conv = drivers::ConvertToGrey(format, m.data.data(), m.data.size(), m.step, view);
    if (!conv.ok()) {
      Unreadable(s, position, t,
                 std::string("malformed image (step ") + std::to_string(m.step) + ", " + std::to_string(m.data.size()) +
                     " bytes): " + conv.message());
      return true;
    }
    std::uint64_t index = 0;
    const Status st = writer_.AddImage(grey_.data(), &index);
    if (!st.ok()) {
      *error = st.message();
      return false;
    }
    const std::int64_t ns = static_cast<std::int64_t>(m.header.stamp.sec) * 1000000000LL + m.header.stamp.nsec;
    frames_[s].push_back(Frame{ns, position, index});
    ++side.read;
    return true;
  }

  const RosbagSpoolOptions& options_;
  int fd_;
  RosbagSpoolReport* report_;
  drivers::SpoolWriter writer_;
  std::vector<Frame> frames_[2];
  std::vector<std::uint8_t> grey_;
};

}  // namespace

bool WriteRosbagSpool(const RosbagSpoolOptions& options, int spool_fd, RosbagSpoolReport* report, std::string* error) {
  *report = RosbagSpoolReport{};
  error->clear();
  const std::string topics[2] = {WithSlash(options.topics[0]), WithSlash(options.topics[1])};
  for (int s = 0; s < 2; ++s) report->side[s].topic = topics[s];
  if (topics[0].empty() || topics[1].empty()) {
    *error = "both topics are needed (--left TOPIC --right TOPIC)";
    return false;
  }
  if (topics[0] == topics[1]) {
    *error = "--left and --right name the same topic " + topics[0];
    return false;
  }
  try {
    rosbag::Bag bag;
    try {
      bag.open(options.path, rosbag::bagmode::Read);
    } catch (const std::exception& e) {
      // The index is at the end of the file: a recording cut off has none.
      *error = std::string("cannot open the bag: ") + e.what() +
               " (a bag whose recording was cut off needs 'rosbag reindex' first)";
      return false;
    }
    *error = CheckConnections(bag, topics);
    if (!error->empty()) return false;
    BagReader reader(options, spool_fd, report);
    if (!reader.ReadAll(bag, topics, error)) return false;
    return reader.Finish(error);
  } catch (const std::exception& e) {
    *error = std::string("cannot read the bag: ") + e.what();
    return false;
  }
}

std::string RosbagSummary(const RosbagSpoolReport& r, std::int64_t pair_tolerance_ns) {
  char head[160];
  std::snprintf(head, sizeof(head), "%llu pairs of %dx%d (tolerance %.3g ms)", static_cast<unsigned long long>(r.pairs),
                r.width, r.height, static_cast<double>(pair_tolerance_ns) * 1e-6);
  std::string out = head;
  for (int s = 0; s < 2; ++s) {
    const RosbagSideReport& d = r.side[s];
    out += std::string("; ") + kSideName[s] + " " + d.topic + " (" + (d.encoding.empty() ? "?" : d.encoding) +
           "): " + std::to_string(d.messages) + " messages, " + std::to_string(d.unreadable) + " unreadable, " +
           std::to_string(d.unpaired) + " unpaired, " + std::to_string(d.duplicate_stamps) + " repeated stamps";
    if (d.beyond_capacity > 0) out += ", " + std::to_string(d.beyond_capacity) + " beyond capacity (not played)";
  }
  return out;
}

}  // namespace swba::tools
