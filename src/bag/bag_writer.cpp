// BagWriter: MCAP (chunked, with indexes and summary) and rosbag2 sqlite3 (directory + .db3).
#include "liod/bag/bag_writer.hpp"

#include <sqlite3.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <map>

#include "mcap_format.hpp"

namespace liod::bag {
namespace {

struct WriterTopic {
  std::string name;
  std::string type;
  Encoding encoding = Encoding::kCdr;
  std::string schema;
  std::uint64_t count = 0;
};

// The topic bookkeeping both writers share.
class TopicTable {
 public:
  std::expected<std::size_t, std::string> add(const std::string& name, const std::string& type,
                                              Encoding encoding, const std::string& schema) {
    if (closed_) return std::unexpected(std::string("bag writer: already closed"));
    if (std::any_of(topics_.begin(), topics_.end(),
                    [&](const WriterTopic& t) { return t.name == name; })) {
      return std::unexpected("bag writer: topic " + name + " added twice");
    }
    topics_.push_back({name, type, encoding, schema, 0});
    return topics_.size() - 1;
  }
  std::expected<void, std::string> check(std::size_t topic, std::int64_t log_time_ns) {
    if (closed_) return std::unexpected(std::string("bag writer: already closed"));
    if (topic >= topics_.size()) return std::unexpected(std::string("bag writer: no such topic"));
    if (log_time_ns < 0) return std::unexpected(std::string("bag writer: negative log time"));
    ++topics_[topic].count;
    start_ns_ = std::min(start_ns_, log_time_ns);
    end_ns_ = std::max(end_ns_, log_time_ns);
    ++messages_;
    return {};
  }

  std::vector<WriterTopic> topics_;
  std::int64_t start_ns_ = INT64_MAX;
  std::int64_t end_ns_ = 0;
  std::uint64_t messages_ = 0;
  bool closed_ = false;
};

const char* serialization(Encoding e) {
  return e == Encoding::kRos1 ? "ros1" : "cdr";
}

// ---------------------------------------------------------------------------------------------
class McapWriter final : public BagWriter {
 public:
  McapWriter(const BagWriterOptions& o, std::ofstream file, std::string path)
      : options_(o), file_(std::move(file)), path_(std::move(path)) {
    compression_ = o.compression == McapCompression::kZstd  ? "zstd"
                   : o.compression == McapCompression::kLz4 ? "lz4"
                                                            : "";
    std::vector<std::uint8_t> b(mcap::kMagic.begin(), mcap::kMagic.end());
    mcap::Out out(b);
    const std::size_t at = out.begin_record(mcap::kHeader);
    out.str("ros2");
    out.str("liod");
    out.end_record(at);
    emit(b);
  }
  ~McapWriter() override {
    if (!table_.closed_) (void)close();
  }

  std::expected<std::size_t, std::string> add_topic(const std::string& name,
                                                    const std::string& type, Encoding encoding,
                                                    const std::string& schema) override {
    auto id = table_.add(name, type, encoding, schema);
    if (!id) return id;
    // Schema and channel ids start at 1 (0 means "no schema").
    mcap::Out out(chunk_);
    definition_records(out, *id);
    return id;
  }

  std::expected<void, std::string> write(std::size_t topic, std::int64_t log_time_ns,
                                         std::span<const std::uint8_t> data) override {
    if (auto r = table_.check(topic, log_time_ns); !r) return r;
    const auto channel = static_cast<std::uint16_t>(topic + 1);
    const auto t = static_cast<std::uint64_t>(log_time_ns);
    index_[channel].emplace_back(t, chunk_.size());
    mcap::Out out(chunk_);
    const std::size_t at = out.begin_record(mcap::kMessage);
    out.put(channel);
    out.put(sequence_[channel]++);
    out.put(t);  // log_time
    out.put(t);  // publish_time
    out.bytes(data);
    out.end_record(at);
    chunk_start_ = std::min(chunk_start_, t);
    chunk_end_ = std::max(chunk_end_, t);
    if (chunk_.size() >= options_.chunk_size) return flush_chunk();
    return {};
  }

  std::expected<void, std::string> close() override {
    if (table_.closed_) return {};
    if (auto r = flush_chunk(); !r) return r;
    table_.closed_ = true;
    std::vector<std::uint8_t> b;
    mcap::Out out(b);
    std::size_t at = out.begin_record(mcap::kDataEnd);
    out.put(std::uint32_t{0});  // data section CRC: not computed
    out.end_record(at);
    const std::uint64_t summary_start = offset_ + b.size();
    // Summary: schemas and channels, statistics, chunk indexes; then the offsets of each group.
    struct Group {
      std::uint8_t op;
      std::uint64_t start, length;
    };
    std::vector<Group> groups;
    auto group = [&](std::uint8_t op, auto&& body) {
      const std::uint64_t start = offset_ + b.size();
      body();
      groups.push_back({op, start, offset_ + b.size() - start});
    };
    group(mcap::kSchema, [&] {
      for (std::size_t i = 0; i < table_.topics_.size(); ++i) schema_record(out, i);
    });
    group(mcap::kChannel, [&] {
      for (std::size_t i = 0; i < table_.topics_.size(); ++i) channel_record(out, i);
    });
    group(mcap::kStatistics, [&] {
      const std::size_t s = out.begin_record(mcap::kStatistics);
      out.put(table_.messages_);
      out.put(static_cast<std::uint16_t>(table_.topics_.size()));
      out.put(static_cast<std::uint32_t>(table_.topics_.size()));
      out.put(std::uint32_t{0});  // attachments
      out.put(std::uint32_t{0});  // metadata
      out.put(static_cast<std::uint32_t>(chunk_indexes_.size()));
      out.put(static_cast<std::uint64_t>(table_.messages_ > 0 ? table_.start_ns_ : 0));
      out.put(static_cast<std::uint64_t>(table_.end_ns_));
      out.put(static_cast<std::uint32_t>(table_.topics_.size() * 10));
      for (std::size_t i = 0; i < table_.topics_.size(); ++i) {
        out.put(static_cast<std::uint16_t>(i + 1));
        out.put(table_.topics_[i].count);
      }
      out.end_record(s);
    });
    if (!chunk_indexes_.empty()) {
      group(mcap::kChunkIndex, [&] { out.bytes(chunk_indexes_); });
    }
    const std::uint64_t summary_offset_start = offset_ + b.size();
    for (const Group& g : groups) {
      const std::size_t s = out.begin_record(mcap::kSummaryOffset);
      out.put(g.op);
      out.put(g.start);
      out.put(g.length);
      out.end_record(s);
    }
    at = out.begin_record(mcap::kFooter);
    out.put(summary_start);
    out.put(summary_offset_start);
    out.put(std::uint32_t{0});  // summary CRC: not computed
    out.end_record(at);
    out.bytes(mcap::kMagic);
    emit(b);
    file_.close();
    if (!file_) return std::unexpected(path_ + ": write failed");
    return {};
  }

 private:
  void schema_record(mcap::Out& out, std::size_t i) {
    const WriterTopic& t = table_.topics_[i];
    const std::size_t at = out.begin_record(mcap::kSchema);
    out.put(static_cast<std::uint16_t>(i + 1));
    out.str(t.type);
    out.str(t.encoding == Encoding::kRos1 ? "ros1msg" : "ros2msg");
    out.str(t.schema);  // data: uint32 length + bytes, as a string
    out.end_record(at);
  }
  void channel_record(mcap::Out& out, std::size_t i) {
    const WriterTopic& t = table_.topics_[i];
    const std::size_t at = out.begin_record(mcap::kChannel);
    out.put(static_cast<std::uint16_t>(i + 1));
    out.put(static_cast<std::uint16_t>(i + 1));
    out.str(t.name);
    out.str(serialization(t.encoding));
    // metadata: {"offered_qos_profiles": ""}, as rosbag2's MCAP storage writes the key
    std::vector<std::uint8_t> map;
    mcap::Out m(map);
    m.str("offered_qos_profiles");
    m.str("");
    out.put(static_cast<std::uint32_t>(map.size()));
    out.bytes(map);
    out.end_record(at);
  }
  void definition_records(mcap::Out& out, std::size_t i) {
    schema_record(out, i);
    channel_record(out, i);
  }

  void emit(std::span<const std::uint8_t> b) {
    file_.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    offset_ += b.size();
  }

  // Writes the open chunk, its message indexes, and keeps its chunk index for the summary.
  std::expected<void, std::string> flush_chunk() {
    if (chunk_.empty()) return {};
    auto packed = mcap::compress(compression_, chunk_);
    if (!packed) return std::unexpected(path_ + ": " + packed.error());
    if (index_.empty()) chunk_start_ = chunk_end_ = 0;  // definitions only
    std::vector<std::uint8_t> b;
    mcap::Out out(b);
    const std::uint64_t chunk_at = offset_;
    std::size_t at = out.begin_record(mcap::kChunk);
    out.put(chunk_start_);
    out.put(chunk_end_);
    out.put(static_cast<std::uint64_t>(chunk_.size()));
    out.put(mcap::crc32(chunk_));
    out.str(compression_);
    out.put(static_cast<std::uint64_t>(packed->size()));
    out.bytes(*packed);
    out.end_record(at);
    const std::uint64_t chunk_length = b.size();
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    for (const auto& [channel, entries] : index_) {
      index_offsets[channel] = offset_ + b.size();
      at = out.begin_record(mcap::kMessageIndex);
      out.put(channel);
      out.put(static_cast<std::uint32_t>(entries.size() * 16));
      for (const auto& [t, off] : entries) {
        out.put(t);
        out.put(static_cast<std::uint64_t>(off));
      }
      out.end_record(at);
    }
    const std::uint64_t index_length = b.size() - chunk_length;
    emit(b);
    mcap::Out ci(chunk_indexes_);
    at = ci.begin_record(mcap::kChunkIndex);
    ci.put(chunk_start_);
    ci.put(chunk_end_);
    ci.put(chunk_at);
    ci.put(chunk_length);
    ci.put(static_cast<std::uint32_t>(index_offsets.size() * 10));
    for (const auto& [channel, off] : index_offsets) {
      ci.put(channel);
      ci.put(off);
    }
    ci.put(index_length);
    ci.str(compression_);
    ci.put(static_cast<std::uint64_t>(packed->size()));
    ci.put(static_cast<std::uint64_t>(chunk_.size()));
    ci.end_record(at);
    chunk_.clear();
    index_.clear();
    chunk_start_ = UINT64_MAX;
    chunk_end_ = 0;
    if (!file_) return std::unexpected(path_ + ": write failed");
    return {};
  }

  BagWriterOptions options_;
  std::ofstream file_;
  std::string path_;
  std::string compression_;
  TopicTable table_;
  std::uint64_t offset_ = 0;
  std::vector<std::uint8_t> chunk_;  // the open chunk's records
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::size_t>>> index_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
  std::uint64_t chunk_start_ = UINT64_MAX;
  std::uint64_t chunk_end_ = 0;
  std::vector<std::uint8_t> chunk_indexes_;  // ChunkIndex records for the summary
};

// ---------------------------------------------------------------------------------------------
// rosbag2 Humble: schema version 3, metadata version 5.
constexpr const char* kSqliteSchema =
    "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);"
    "CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,"
    "metadata TEXT NOT NULL);"
    "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
    "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);"
    "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
    "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
    "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
    "INSERT INTO schema VALUES (3, 'humble');";

class SqliteWriter final : public BagWriter {
 public:
  ~SqliteWriter() override {
    if (!table_.closed_) (void)close();
    sqlite3_finalize(insert_);
    sqlite3_close(db_);
  }

  std::expected<void, std::string> open(const std::filesystem::path& dir) {
    dir_ = dir;
    std::error_code ec;
    if (std::filesystem::exists(dir, ec)) {
      return std::unexpected(dir.string() + ": exists (a rosbag2 directory is written new)");
    }
    std::filesystem::create_directories(dir, ec);
    if (ec) return std::unexpected(dir.string() + ": " + ec.message());
    std::string name = dir.filename().string();
    if (name.empty()) name = dir.parent_path().filename().string();
    file_name_ = name + "_0.db3";
    if (sqlite3_open_v2((dir / file_name_).c_str(), &db_,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
      return std::unexpected(fail("cannot create"));
    }
    if (!exec("PRAGMA journal_mode=MEMORY; PRAGMA synchronous=OFF;") || !exec(kSqliteSchema) ||
        !exec("BEGIN")) {
      return std::unexpected(fail("cannot create the tables"));
    }
    if (sqlite3_prepare_v2(db_, "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                           -1, &insert_, nullptr) != SQLITE_OK) {
      return std::unexpected(fail("prepare"));
    }
    return {};
  }

  std::expected<std::size_t, std::string> add_topic(const std::string& name,
                                                    const std::string& type, Encoding encoding,
                                                    const std::string& schema) override {
    auto id = table_.add(name, type, encoding, schema);
    if (!id) return id;
    sqlite3_stmt* s = nullptr;
    bool ok = sqlite3_prepare_v2(db_, "INSERT INTO topics VALUES (?, ?, ?, ?, '')", -1, &s,
                                 nullptr) == SQLITE_OK;
    ok = ok && sqlite3_bind_int64(s, 1, static_cast<std::int64_t>(*id + 1)) == SQLITE_OK &&
         sqlite3_bind_text(s, 2, name.c_str(), -1, SQLITE_TRANSIENT) == SQLITE_OK &&
         sqlite3_bind_text(s, 3, type.c_str(), -1, SQLITE_TRANSIENT) == SQLITE_OK &&
         sqlite3_bind_text(s, 4, serialization(encoding), -1, SQLITE_STATIC) == SQLITE_OK &&
         sqlite3_step(s) == SQLITE_DONE;
    sqlite3_finalize(s);
    if (!ok) return std::unexpected(fail("adding topic " + name));
    return id;
  }

  std::expected<void, std::string> write(std::size_t topic, std::int64_t log_time_ns,
                                         std::span<const std::uint8_t> data) override {
    if (auto r = table_.check(topic, log_time_ns); !r) return r;
    sqlite3_reset(insert_);
    const bool ok =
        sqlite3_bind_int64(insert_, 1, static_cast<std::int64_t>(topic + 1)) == SQLITE_OK &&
        sqlite3_bind_int64(insert_, 2, log_time_ns) == SQLITE_OK &&
        sqlite3_bind_blob64(insert_, 3, data.data(), data.size(), SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(insert_) == SQLITE_DONE;
    if (!ok) return std::unexpected(fail("writing a message"));
    // Commit now and then, so the journal stays small.
    if (table_.messages_ % 1000 == 0 && (!exec("COMMIT") || !exec("BEGIN"))) {
      return std::unexpected(fail("commit"));
    }
    return {};
  }

  std::expected<void, std::string> close() override {
    if (table_.closed_) return {};
    table_.closed_ = true;
    const std::string yaml = metadata_yaml();
    sqlite3_stmt* s = nullptr;
    bool ok = sqlite3_prepare_v2(db_, "INSERT INTO metadata VALUES (1, 5, ?)", -1, &s, nullptr) ==
                  SQLITE_OK &&
              sqlite3_bind_text(s, 1, yaml.c_str(), -1, SQLITE_TRANSIENT) == SQLITE_OK &&
              sqlite3_step(s) == SQLITE_DONE;
    sqlite3_finalize(s);
    ok = ok && exec("COMMIT");
    if (!ok) return std::unexpected(fail("closing"));
    std::ofstream f(dir_ / "metadata.yaml");
    f << yaml << '\n';
    f.close();
    if (!f) return std::unexpected((dir_ / "metadata.yaml").string() + ": write failed");
    return {};
  }

 private:
  bool exec(const char* sql) {
    return sqlite3_exec(db_, sql, nullptr, nullptr, nullptr) == SQLITE_OK;
  }
  std::string fail(const std::string& what) const {
    return (dir_ / file_name_).string() + ": " + what + ": " +
           (db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory");
  }

  // metadata.yaml as rosbag2 (Humble, version 5) writes it.
  std::string metadata_yaml() const {
    const std::int64_t start = table_.messages_ > 0 ? table_.start_ns_ : 0;
    const std::int64_t duration = table_.messages_ > 0 ? table_.end_ns_ - table_.start_ns_ : 0;
    YAML::Emitter y;
    y << YAML::BeginMap << YAML::Key << "rosbag2_bagfile_information" << YAML::Value
      << YAML::BeginMap;
    y << YAML::Key << "version" << YAML::Value << 5;
    y << YAML::Key << "storage_identifier" << YAML::Value << "sqlite3";
    y << YAML::Key << "duration" << YAML::Value << YAML::BeginMap << YAML::Key << "nanoseconds"
      << YAML::Value << duration << YAML::EndMap;
    y << YAML::Key << "starting_time" << YAML::Value << YAML::BeginMap << YAML::Key
      << "nanoseconds_since_epoch" << YAML::Value << start << YAML::EndMap;
    y << YAML::Key << "message_count" << YAML::Value << table_.messages_;
    y << YAML::Key << "topics_with_message_count" << YAML::Value << YAML::BeginSeq;
    for (const WriterTopic& t : table_.topics_) {
      y << YAML::BeginMap << YAML::Key << "topic_metadata" << YAML::Value << YAML::BeginMap;
      y << YAML::Key << "name" << YAML::Value << t.name;
      y << YAML::Key << "type" << YAML::Value << t.type;
      y << YAML::Key << "serialization_format" << YAML::Value << serialization(t.encoding);
      y << YAML::Key << "offered_qos_profiles" << YAML::Value << YAML::DoubleQuoted << "";
      y << YAML::EndMap;
      y << YAML::Key << "message_count" << YAML::Value << t.count << YAML::EndMap;
    }
    y << YAML::EndSeq;
    y << YAML::Key << "compression_format" << YAML::Value << YAML::DoubleQuoted << "";
    y << YAML::Key << "compression_mode" << YAML::Value << YAML::DoubleQuoted << "";
    y << YAML::Key << "relative_file_paths" << YAML::Value << YAML::BeginSeq << file_name_
      << YAML::EndSeq;
    y << YAML::Key << "files" << YAML::Value << YAML::BeginSeq << YAML::BeginMap;
    y << YAML::Key << "path" << YAML::Value << file_name_;
    y << YAML::Key << "starting_time" << YAML::Value << YAML::BeginMap << YAML::Key
      << "nanoseconds_since_epoch" << YAML::Value << start << YAML::EndMap;
    y << YAML::Key << "duration" << YAML::Value << YAML::BeginMap << YAML::Key << "nanoseconds"
      << YAML::Value << duration << YAML::EndMap;
    y << YAML::Key << "message_count" << YAML::Value << table_.messages_;
    y << YAML::EndMap << YAML::EndSeq;
    y << YAML::EndMap << YAML::EndMap;
    return y.c_str();
  }

  std::filesystem::path dir_;
  std::string file_name_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  TopicTable table_;
};

}  // namespace

bool parse_mcap_compression(const std::string& name, McapCompression& out) {
  if (name == "none") {
    out = McapCompression::kNone;
  } else if (name == "zstd") {
    out = McapCompression::kZstd;
  } else if (name == "lz4") {
    out = McapCompression::kLz4;
  } else {
    return false;
  }
  return true;
}

std::expected<std::unique_ptr<BagWriter>, std::string> BagWriter::create(
    const std::filesystem::path& path, const BagWriterOptions& options) {
  if (options.storage == BagStorage::kSqlite3) {
    auto w = std::make_unique<SqliteWriter>();
    if (auto r = w->open(path); !r) return std::unexpected(r.error());
    return w;
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return std::unexpected(path.string() + ": cannot create");
  return std::make_unique<McapWriter>(options, std::move(f), path.string());
}

}  // namespace liod::bag
