// ROS 2 recordings as a Recording (io/recording.hpp): a rosbag2 directory (metadata.yaml and the
// .mcap or .db3 files it lists, in its order: a split recording), or a single .mcap or .db3 file.
// Messages are CDR (io/wire.hpp). MCAP through io/mcap.cpp; SQLite3 through Debian's libsqlite3,
// rosbag2's schema: topics(id, name, type, serialization_format, …), messages(id, topic_id,
// timestamp, data).
#include <sqlite3.h>

#include <algorithm>
#include <cctype>
#include <fmt/format.h>
#include <map>
#include <set>
#include <sstream>

#include "common/error.hpp"
#include "io/files.hpp"
#include "io/mcap.hpp"
#include "io/recording.hpp"
#include "io/ros_messages.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

namespace {

bool EndsWith(const std::string& s, const std::string& e) { return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0; }
bool StorageFile(const fs::path& p) { return EndsWith(p.string(), ".mcap") || EndsWith(p.string(), ".db3"); }

// The storage files of a rosbag2 directory without metadata.yaml (a recorder killed before it
// wrote it), in split order: by the number before the extension (NAME_2 before NAME_10).
std::vector<std::string> StorageFilesInOrder(const std::string& dir) {
  std::vector<std::pair<long, std::string>> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || !StorageFile(e.path())) continue;
    const std::string stem = e.path().stem().string();
    size_t digits = stem.size();
    while (digits > 0 && std::isdigit(static_cast<unsigned char>(stem[digits - 1]))) --digits;
    const long n = digits < stem.size() && stem.size() - digits < 10 ? std::stol(stem.substr(digits)) : -1;
    files.emplace_back(n, e.path().string());
  }
  std::sort(files.begin(), files.end());
  std::vector<std::string> out;
  for (const auto& [n, p] : files) out.push_back(p);
  return out;
}

// The top-level field names lidvel reads each ROS 2 type with (io/ros_messages.cpp): a recording's
// schema (MCAP's ros2msg text) that names other fields is a different definition.
const std::map<std::string, std::vector<std::string>>& ExpectedFields() {
  static const std::map<std::string, std::vector<std::string>> f = {
      {"sensor_msgs/PointCloud2", {"header", "height", "width", "fields", "is_bigendian", "point_step", "row_step", "data", "is_dense"}},
      {"sensor_msgs/Image", {"header", "height", "width", "encoding", "is_bigendian", "step", "data"}},
      {"sensor_msgs/CompressedImage", {"header", "format", "data"}},
      {"sensor_msgs/CameraInfo", {"header", "height", "width", "distortion_model", "d", "k", "r", "p", "binning_x", "binning_y", "roi"}},
      {"nav_msgs/Odometry", {"header", "child_frame_id", "pose", "twist"}},
      {"geometry_msgs/PoseStamped", {"header", "pose"}},
      {"tf2_msgs/TFMessage", {"transforms"}},
      {"sensor_msgs/Imu", {"header", "orientation", "orientation_covariance", "angular_velocity", "angular_velocity_covariance",
                           "linear_acceleration", "linear_acceleration_covariance"}},
      {"livox_ros_driver2/CustomMsg", {"header", "timebase", "point_num", "lidar_id", "rsvd", "points"}},
      {"livox_ros_driver/CustomMsg", {"header", "timebase", "point_num", "lidar_id", "rsvd", "points"}},
  };
  return f;
}

// The field names of a ros2msg definition's first section (constants and comments left out).
std::vector<std::string> SchemaFields(const std::string& text) {
  std::vector<std::string> names;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("====", 0) == 0) break;
    line = line.substr(0, line.find('#'));
    std::istringstream t(line);
    std::string type, name, third;
    if (!(t >> type >> name)) continue;
    if (name.find('=') != std::string::npos || ((t >> third) && third[0] == '=')) continue;   // a constant
    names.push_back(name);
  }
  return names;
}

// One SQLite3 file of a rosbag2 recording.
class Db3File {
 public:
  explicit Db3File(const std::string& path) : path_(path) {
    const bool opened = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK &&
                        sqlite3_prepare_v2(db_, "SELECT data FROM messages WHERE id = ?", -1, &data_, nullptr) == SQLITE_OK;
    if (!opened) {   // the destructor does not run for a constructor that throws
      const std::string why = db_ ? sqlite3_errmsg(db_) : "?";
      sqlite3_finalize(data_);
      sqlite3_close(db_);
      throw InputError(path_, "", "", "not a readable rosbag2 SQLite3 file (cannot open): " + why);
    }
  }
  ~Db3File() {
    sqlite3_finalize(data_);
    sqlite3_close(db_);
  }
  Db3File(const Db3File&) = delete;
  Db3File& operator=(const Db3File&) = delete;

  struct Topic {
    std::string name, type, format;
  };
  std::map<int64_t, Topic> Topics() {
    std::map<int64_t, Topic> out;
    sqlite3_stmt* s = nullptr;
    Prepare("SELECT id, name, type, serialization_format FROM topics", &s);
    while (Step(s)) out[sqlite3_column_int64(s, 0)] = {Text(s, 1), Text(s, 2), Text(s, 3)};
    sqlite3_finalize(s);
    return out;
  }
  // (topic id, timestamp, message id) of every message, by timestamp.
  std::vector<std::tuple<int64_t, int64_t, int64_t>> Messages() {
    std::vector<std::tuple<int64_t, int64_t, int64_t>> out;
    sqlite3_stmt* s = nullptr;
    Prepare("SELECT topic_id, timestamp, id FROM messages ORDER BY timestamp, id", &s);
    while (Step(s)) out.emplace_back(sqlite3_column_int64(s, 0), sqlite3_column_int64(s, 1), sqlite3_column_int64(s, 2));
    sqlite3_finalize(s);
    return out;
  }
  std::vector<uint8_t> Data(int64_t id) const {
    sqlite3_reset(data_);
    sqlite3_bind_int64(data_, 1, id);
    const int rc = sqlite3_step(data_);
    if (rc != SQLITE_ROW) Fail(fmt::format("message id {} cannot be read", id));
    const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(data_, 0));
    const int n = sqlite3_column_bytes(data_, 0);
    std::vector<uint8_t> out(p, p + n);
    sqlite3_reset(data_);   // no read transaction left open between frames
    return out;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(path_, "", "", fmt::format("not a readable rosbag2 SQLite3 file ({}): {}", what, db_ ? sqlite3_errmsg(db_) : "?"));
  }
  void Prepare(const char* sql, sqlite3_stmt** s) {
    if (sqlite3_prepare_v2(db_, sql, -1, s, nullptr) != SQLITE_OK) Fail(sql);
  }
  bool Step(sqlite3_stmt* s) {
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sqlite3_finalize(s);
    Fail("reading");
  }
  static std::string Text(sqlite3_stmt* s, int col) {
    const unsigned char* t = sqlite3_column_text(s, col);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  std::string path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* data_ = nullptr;
};

class Ros2Recording : public Recording {
 public:
  explicit Ros2Recording(const std::string& path) : input_(path) {
    if (fs::is_directory(path) && fs::exists(fs::path(path) / "metadata.yaml")) {
      ReadMetadata(path);
    } else if (fs::is_directory(path)) {
      paths_ = StorageFilesInOrder(path);
      note_ = fmt::format("no metadata.yaml: its {} storage file(s) in split order", paths_.size());
    } else {
      CheckRegularFile(path, "", "recording");
      paths_.push_back(path);
    }
    for (size_t f = 0; f < paths_.size(); ++f) {
      if (!fs::exists(paths_[f])) throw InputError(paths_[f], "", "", "file of the recording does not exist");
      if (EndsWith(paths_[f], ".mcap")) IndexMcap(f);
      else if (EndsWith(paths_[f], ".db3")) IndexDb3(f);
      else throw InputError(paths_[f], "", "", "neither .mcap nor .db3 (rosbag2 storage)");
    }
  }
  const char* kind() const override { return fs::is_directory(input_) ? "rosbag2" : EndsWith(input_, ".mcap") ? "mcap" : "rosbag2"; }
  Wire wire() const override { return Wire::kCdr; }
  const std::vector<std::string>& paths() const override { return paths_; }
  const std::map<std::string, TopicStat>& stats() const override { return stats_; }
  std::string Describe() const override {
    std::string s = fs::is_directory(input_) ? fmt::format("rosbag2: {} ({} file(s){})\n", input_, paths_.size(), note_.empty() ? "" : "; " + note_) : "";
    for (const std::string& p : paths_)
      s += fmt::format("{}: {} ({:.1f} MB)\n", EndsWith(p, ".mcap") ? "mcap" : "sqlite3", p, static_cast<double>(fs::file_size(p)) / 1e6);
    return s;
  }

  std::vector<MessageRef> Index(const std::string& topic) override {
    CheckSchema(topic);
    std::vector<MessageRef> out;
    const auto it = by_topic_.find(topic);
    if (it == by_topic_.end()) return out;
    std::map<size_t, size_t> per_file;
    for (size_t slot : it->second) out.push_back(MessageRef{slots_[slot].file, per_file[slots_[slot].file]++, 0, slot});
    return out;
  }

  std::vector<uint8_t> Raw(const MessageRef& r, const std::string& topic) const override {
    const Slot& s = slots_[r.slot];
    try {
      if (mcap_[s.file]) return mcap_[s.file]->Data(mcap_[s.file]->messages()[s.index]);
      return db3_[s.file]->Data(static_cast<int64_t>(s.index));
    } catch (const InputError& e) {
      throw InputError(path(r), Where(r, topic), e.field(), std::string("cannot read the message: ") + e.what());
    }
  }

 private:
  struct Slot {
    size_t file = 0;
    size_t index = 0;   // MCAP: into the reader's messages; SQLite: the message id
  };

  void ReadMetadata(const std::string& dir) {
    const std::string meta = (fs::path(dir) / "metadata.yaml").string();
    const YAML::Node root = LoadYamlFile(meta);
    const YamlContext y(meta);
    const YAML::Node info = root["rosbag2_bagfile_information"];
    if (!info.IsMap()) y.Fail("rosbag2_bagfile_information", "missing: not a rosbag2 metadata.yaml");
    const std::string storage = info["storage_identifier"] ? info["storage_identifier"].as<std::string>() : "";
    if (storage != "mcap" && storage != "sqlite3") y.Fail("storage_identifier", "'" + storage + "' (lidvel reads mcap and sqlite3)");
    const std::string mode = info["compression_mode"] ? info["compression_mode"].as<std::string>() : "";
    if (!mode.empty() && mode != "NONE")
      y.Fail("compression_mode", fmt::format("'{}' ({}): rosbag2's own compression is not read; decompress first (`ros2 bag decompress`, "
                                             "or record MCAP with chunk compression)", mode,
                                             info["compression_format"] ? info["compression_format"].as<std::string>() : ""));
    const YAML::Node files = info["relative_file_paths"];
    if (!files.IsSequence() || files.size() == 0) y.Fail("relative_file_paths", "no files listed");
    // Relative to the directory; rosbag2 before Galactic wrote them with the directory's own name
    // in front (relative to its parent): then the file name alone.
    for (const auto& f : files) {
      const fs::path rel = f.as<std::string>();
      const fs::path p = fs::path(dir) / rel;
      paths_.push_back((fs::exists(p) || fs::exists(fs::path(dir) / rel.filename()) == false ? p : fs::path(dir) / rel.filename()).string());
    }
  }

  void AddTopic(size_t file, const std::string& topic, const std::string& type, const std::string& encoding) {
    TopicStat& s = stats_[topic];
    // A non-CDR channel keeps its encoding in its type, so no role takes it.
    const std::string t = encoding == "cdr" ? RosTypeName(type) : encoding + ":" + type;
    if (!s.type.empty() && s.type != t)
      throw InputError(paths_[file], "topic " + topic, "type", fmt::format("{} here but {} in another file of the recording", type, s.recorded));
    s.type = t;
    s.recorded = encoding == "cdr" ? type : type + " (" + encoding + ")";
  }
  void AddMessage(size_t file, const std::string& topic, size_t index, int64_t log_time) {
    TopicStat& s = stats_[topic];
    ++s.count;
    s.begin_ns = std::min(s.begin_ns, log_time);
    s.end_ns = std::max(s.end_ns, log_time);
    by_topic_[topic].push_back(slots_.size());
    slots_.push_back({file, index});
  }

  void IndexMcap(size_t f) {
    auto reader = std::make_unique<mcap::Reader>(paths_[f]);
    for (const auto& [id, ch] : reader->channels()) {
      const auto s = reader->schemas().find(ch.schema_id);
      AddTopic(f, ch.topic, s == reader->schemas().end() ? "" : s->second.name, ch.message_encoding);
      if (s != reader->schemas().end() && s->second.encoding == "ros2msg") schema_[ch.topic] = {paths_[f], s->second.data};
    }
    const auto& msgs = reader->messages();
    for (size_t i = 0; i < msgs.size(); ++i) AddMessage(f, reader->channels().at(msgs[i].channel).topic, i, static_cast<int64_t>(msgs[i].log_time));
    mcap_.push_back(std::move(reader));
    db3_.emplace_back();
  }

  void IndexDb3(size_t f) {
    auto db = std::make_unique<Db3File>(paths_[f]);
    const auto topics = db->Topics();
    for (const auto& [id, t] : topics) AddTopic(f, t.name, t.type, t.format);
    for (const auto& [topic_id, stamp, id] : db->Messages()) {
      const auto t = topics.find(topic_id);
      if (t == topics.end()) throw InputError(paths_[f], fmt::format("message id {}", id), "topic_id", fmt::format("topic {} is not in the topics table", topic_id));
      AddMessage(f, t->second.name, static_cast<size_t>(id), stamp);
    }
    mcap_.emplace_back();
    db3_.push_back(std::move(db));
  }

  // An MCAP channel's ros2msg schema must name the fields lidvel reads, in order.
  void CheckSchema(const std::string& topic) const {
    const auto s = schema_.find(topic);
    const auto st = stats_.find(topic);
    if (s == schema_.end() || st == stats_.end()) return;
    const auto want = ExpectedFields().find(st->second.type);
    if (want == ExpectedFields().end()) return;
    const std::vector<std::string> have = SchemaFields(s->second.second);
    if (have != want->second) {
      auto join = [](const std::vector<std::string>& v) {
        std::string o;
        for (const auto& x : v) o += (o.empty() ? "" : " ") + x;
        return o;
      };
      throw InputError(s->second.first, "channel " + topic, "schema",
                       fmt::format("{} with fields [{}]; lidvel reads [{}]: a different definition", st->second.recorded, join(have),
                                   join(want->second)));
    }
  }

  std::string input_, note_;
  std::vector<std::string> paths_;
  std::map<std::string, TopicStat> stats_;
  std::map<std::string, std::vector<size_t>> by_topic_;
  std::map<std::string, std::pair<std::string, std::string>> schema_;   // topic → (file, ros2msg text)
  std::vector<Slot> slots_;
  std::vector<std::unique_ptr<mcap::Reader>> mcap_;
  std::vector<std::unique_ptr<Db3File>> db3_;
};

}  // namespace

bool IsRos2Path(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    const fs::path meta = fs::path(path) / "metadata.yaml";
    if (!fs::exists(meta, ec)) {
      // A recording without its metadata: storage files and nothing a dataset or drive has.
      if (fs::exists(fs::path(path) / "dataset.yaml", ec)) return false;
      for (const auto& e : fs::directory_iterator(path, ec))
        if (e.is_regular_file() && StorageFile(e.path())) return true;
      return false;
    }
    if (!fs::is_regular_file(meta, ec)) return false;
    std::ifstream in(meta);
    std::string head(4096, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    return head.find("rosbag2_bagfile_information") != std::string::npos;
  }
  return EndsWith(path, ".mcap") || EndsWith(path, ".db3");
}

std::unique_ptr<Recording> OpenRos2(const std::string& path) { return std::make_unique<Ros2Recording>(path); }

}  // namespace lidvel::io
