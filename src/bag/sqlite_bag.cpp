// rosbag2's sqlite3 storage: tables topics(id, name, type, serialization_format, ...) and
// messages(id, topic_id, timestamp, data), read-only.
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <map>

#include "readers.hpp"

namespace liod::bag {
namespace {

// A file: URI of `path` (the characters URIs reserve, percent-encoded).
std::string file_uri(const std::filesystem::path& path) {
  std::string uri = "file:";
  for (const char ch : std::filesystem::absolute(path).string()) {
    if (ch == '%' || ch == '?' || ch == '#') {
      char b[4];
      std::snprintf(b, sizeof(b), "%%%02X", static_cast<unsigned char>(ch));
      uri += b;
    } else {
      uri += ch;
    }
  }
  return uri + "?immutable=1";
}

class SqliteBagReader final : public BagReader {
 public:
  ~SqliteBagReader() override {
    sqlite3_finalize(stmt_);
    sqlite3_close(db_);
  }

  std::expected<void, std::string> open(const std::filesystem::path& path) {
    path_ = path.string();
    if (!std::filesystem::is_regular_file(path)) return std::unexpected(path_ + ": no such file");
    if (sqlite3_open_v2(file_uri(path).c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI,
                        nullptr) != SQLITE_OK) {
      return std::unexpected(fail("cannot open"));
    }
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_,
                           "SELECT id, name, type, serialization_format FROM topics ORDER BY id",
                           -1, &s, nullptr) != SQLITE_OK) {
      return std::unexpected(fail("not a rosbag2 sqlite3 file"));
    }
    int rc = SQLITE_OK;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      TopicInfo t;
      t.name = text(s, 1);
      t.type = text(s, 2);
      const std::string format = text(s, 3);
      if (format == "ros1") {
        t.encoding = Encoding::kRos1;
      } else if (format != "cdr" && !format.empty()) {  // empty: old recorders, CDR
        sqlite3_finalize(s);
        return std::unexpected(path_ + ": topic " + t.name + ": serialization_format '" + format +
                               "' is neither cdr nor ros1");
      }
      index_of_id_[sqlite3_column_int64(s, 0)] = topics_.size();
      topics_.push_back(std::move(t));
    }
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) return std::unexpected(fail("reading the topics table"));
    if (sqlite3_prepare_v2(db_, "SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id", -1, &s,
                           nullptr) != SQLITE_OK) {
      return std::unexpected(fail("no messages table"));
    }
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      const auto it = index_of_id_.find(sqlite3_column_int64(s, 0));
      if (it != index_of_id_.end()) {
        topics_[it->second].count = static_cast<std::uint64_t>(sqlite3_column_int64(s, 1));
      }
    }
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) return std::unexpected(fail("counting the messages"));
    return {};
  }

  [[nodiscard]] const std::vector<TopicInfo>& topics() const override { return topics_; }

  void select(const std::vector<std::size_t>& topics) override {
    selected_ = topics;
    selecting_ = true;
    done_ = false;
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
  }

  std::expected<bool, std::string> next(BagMessage& out) override {
    if (!error_.empty()) return std::unexpected(error_);
    if (done_) return false;
    if (stmt_ == nullptr) {
      if (auto r = prepare(); !r) return std::unexpected(error_ = r.error());
    }
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_DONE) {
      done_ = true;
      return false;
    }
    if (rc != SQLITE_ROW) return std::unexpected(error_ = fail("reading the messages"));
    const auto it = index_of_id_.find(sqlite3_column_int64(stmt_, 0));
    if (it == index_of_id_.end()) {
      return std::unexpected(error_ = path_ + ": a message on topic id " +
                                      std::to_string(sqlite3_column_int64(stmt_, 0)) +
                                      " that the topics table does not list");
    }
    out.topic = it->second;
    out.log_time_ns = sqlite3_column_int64(stmt_, 1);
    const auto* b = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, 2));
    const int n = sqlite3_column_bytes(stmt_, 2);
    out.data.assign(b, b + (b != nullptr ? n : 0));
    ++counters_.messages;
    return true;
  }

  [[nodiscard]] BagCounters counters() const override { return counters_; }
  [[nodiscard]] std::string format() const override { return "rosbag2 sqlite3"; }

 private:
  static std::string text(sqlite3_stmt* s, int col) {
    const unsigned char* t = sqlite3_column_text(s, col);
    return t != nullptr ? reinterpret_cast<const char*>(t) : "";
  }
  std::string fail(const std::string& what) const {
    return path_ + ": " + what + ": " + (db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory");
  }

  std::expected<void, std::string> prepare() {
    std::string sql = "SELECT topic_id, timestamp, data FROM messages";
    if (selecting_) {
      sql += " WHERE topic_id IN (";
      bool first = true;
      for (const auto& [id, index] : index_of_id_) {
        if (std::find(selected_.begin(), selected_.end(), index) == selected_.end()) continue;
        if (!first) sql.push_back(',');
        sql.append(std::to_string(id));
        first = false;
      }
      sql += ")";
    }
    sql += " ORDER BY timestamp, id";
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) {
      return std::unexpected(fail("querying the messages"));
    }
    return {};
  }

  std::string path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
  std::map<std::int64_t, std::size_t> index_of_id_;
  std::vector<TopicInfo> topics_;
  std::vector<std::size_t> selected_;
  bool selecting_ = false;
  bool done_ = false;
  std::string error_;
  BagCounters counters_;
};

}  // namespace

std::expected<std::unique_ptr<BagReader>, std::string> open_sqlite_bag(
    const std::filesystem::path& path) {
  auto r = std::make_unique<SqliteBagReader>();
  if (auto o = r->open(path); !o) return std::unexpected(o.error());
  return r;
}

}  // namespace liod::bag
