// MCAP reader (https://mcap.dev/spec): messages in log-time order across chunks that may overlap
// in time, decompressing only the chunks the next message can come from.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <queue>

#include "mcap_format.hpp"
#include "readers.hpp"

namespace liod::bag {
namespace {

using mcap::Cursor;

struct ChannelInfo {
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
};

// A part of the data section that yields messages: a chunk or a message record outside chunks.
struct Unit {
  std::uint64_t offset = 0;  // of the record's opcode
  std::uint64_t length = 0;  // of the record's content
  std::int64_t start_ns = 0;
  bool chunk = false;
  std::vector<std::uint16_t> channels;  // from the chunk index; empty: unknown
  std::string error;                    // found damaged while scanning
};

// A message of a loaded unit, waiting in the time-ordered queue.
struct Pending {
  std::int64_t log_time_ns = 0;
  std::size_t unit = 0;
  std::size_t index = 0;
  std::size_t topic = 0;
  std::shared_ptr<const std::vector<std::uint8_t>> buffer;
  std::size_t offset = 0;
  std::size_t size = 0;
};
struct Later {
  bool operator()(const Pending& a, const Pending& b) const {
    if (a.log_time_ns != b.log_time_ns) return a.log_time_ns > b.log_time_ns;
    if (a.unit != b.unit) return a.unit > b.unit;
    return a.index > b.index;
  }
};

std::string hex_op(std::uint8_t op) {
  char b[8];
  std::snprintf(b, sizeof(b), "0x%02X", op);
  return b;
}

class McapBagReader final : public BagReader {
 public:
  std::expected<void, std::string> open(const std::filesystem::path& path) {
    path_ = path.string();
    file_.open(path, std::ios::binary);
    if (!file_) return std::unexpected(path_ + ": cannot open");
    std::error_code ec;
    size_ = std::filesystem::file_size(path, ec);
    if (ec) return std::unexpected(path_ + ": " + ec.message());
    std::vector<std::uint8_t> magic;
    if (size_ < mcap::kMagic.size() || !read_at(0, mcap::kMagic.size(), magic) ||
        !std::equal(magic.begin(), magic.end(), mcap::kMagic.begin())) {
      return std::unexpected(path_ + ": not an MCAP file (no MCAP0 magic)");
    }
    if (!read_summary()) {
      schemas_.clear();
      channels_.clear();
      units_.clear();
      counts_.clear();
      if (auto r = scan(); !r) return r;
    }
    build_topics();
    return {};
  }

  [[nodiscard]] const std::vector<TopicInfo>& topics() const override { return topics_; }

  void select(const std::vector<std::size_t>& topics) override {
    selected_.assign(topics_.size(), false);
    for (const std::size_t t : topics) {
      if (t < selected_.size()) selected_[t] = true;
    }
  }

  std::expected<bool, std::string> next(BagMessage& out) override {
    if (!error_.empty()) return std::unexpected(error_);
    while (true) {
      while (next_unit_ < units_.size() &&
             (queue_.empty() || units_[next_unit_].start_ns <= queue_.top().log_time_ns)) {
        if (auto r = load(next_unit_); !r) {
          error_ = r.error();
          return std::unexpected(error_);
        }
        ++next_unit_;
      }
      if (queue_.empty()) {
        if (!tail_error_.empty()) {
          error_ = tail_error_;
          return std::unexpected(error_);
        }
        return false;
      }
      const Pending p = queue_.top();
      queue_.pop();
      if (!wanted(p.topic)) {
        ++counters_.skipped_topics;
        continue;
      }
      out.topic = p.topic;
      out.log_time_ns = p.log_time_ns;
      const auto* b = p.buffer->data() + p.offset;
      out.data.assign(b, b + p.size);
      ++counters_.messages;
      return true;
    }
  }

  [[nodiscard]] BagCounters counters() const override { return counters_; }
  [[nodiscard]] std::string format() const override { return "mcap"; }

 private:
  bool read_at(std::uint64_t offset, std::uint64_t n, std::vector<std::uint8_t>& out) {
    if (offset > size_ || n > size_ - offset) return false;
    out.resize(static_cast<std::size_t>(n));
    file_.clear();
    file_.seekg(static_cast<std::streamoff>(offset));
    file_.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(n));
    return static_cast<bool>(file_);
  }

  [[nodiscard]] bool wanted(std::size_t topic) const {
    return selected_.empty() || (topic < selected_.size() && selected_[topic]);
  }

  // Schema, Channel; false when the record is malformed.
  bool definition(std::uint8_t op, std::span<const std::uint8_t> content) {
    Cursor c(content);
    if (op == mcap::kSchema) {
      const auto id = c.get<std::uint16_t>();
      std::string name = c.str();
      c.str();  // encoding
      if (!c.ok()) return false;
      schemas_[id] = std::move(name);
    } else if (op == mcap::kChannel) {
      const auto id = c.get<std::uint16_t>();
      ChannelInfo ch;
      ch.schema_id = c.get<std::uint16_t>();
      ch.topic = c.str();
      ch.message_encoding = c.str();
      if (!c.ok()) return false;
      channels_.try_emplace(id, std::move(ch));
    }
    return true;
  }

  // The summary section named by the footer: schemas, channels, chunk indexes and statistics.
  // False when absent or unusable (the data section is then scanned).
  bool read_summary() {
    if (size_ < 2 * mcap::kMagic.size() + mcap::kFooterRecord) return false;
    std::vector<std::uint8_t> tail;
    const std::uint64_t footer_at = size_ - mcap::kMagic.size() - mcap::kFooterRecord;
    if (!read_at(footer_at, mcap::kFooterRecord + mcap::kMagic.size(), tail)) return false;
    if (!std::equal(mcap::kMagic.begin(), mcap::kMagic.end(), tail.end() - 8)) return false;
    Cursor f(tail);
    if (f.get<std::uint8_t>() != mcap::kFooter || f.get<std::uint64_t>() != 20) return false;
    const auto summary_start = f.get<std::uint64_t>();
    if (summary_start < mcap::kMagic.size() || summary_start >= footer_at) return false;
    std::vector<std::uint8_t> summary;
    if (!read_at(summary_start, footer_at - summary_start, summary)) return false;
    Cursor c(summary);
    bool have_stats = false;
    std::uint64_t stats_messages = 0;
    std::uint32_t stats_chunks = 0;
    while (c.left() > 0) {
      const auto op = c.get<std::uint8_t>();
      const auto len = c.get<std::uint64_t>();
      Cursor r(c.take(len));
      if (!c.ok()) return false;
      if (op == mcap::kSchema || op == mcap::kChannel) {
        if (!definition(op, r.rest())) return false;
      } else if (op == mcap::kChunkIndex) {
        Unit u;
        u.chunk = true;
        u.start_ns = static_cast<std::int64_t>(r.get<std::uint64_t>());
        r.get<std::uint64_t>();  // message_end_time
        u.offset = r.get<std::uint64_t>();
        const auto chunk_length = r.get<std::uint64_t>();
        Cursor offsets(r.take(r.get<std::uint32_t>()));
        while (offsets.ok() && offsets.left() > 0) {
          u.channels.push_back(offsets.get<std::uint16_t>());
          offsets.get<std::uint64_t>();
        }
        if (!r.ok() || !offsets.ok() || chunk_length < mcap::kRecordPrefix) return false;
        u.length = chunk_length - mcap::kRecordPrefix;
        if (u.offset > size_ || chunk_length > size_ - u.offset) return false;
        units_.push_back(std::move(u));
      } else if (op == mcap::kStatistics) {
        stats_messages = r.get<std::uint64_t>();
        r.get<std::uint16_t>();  // schema_count
        r.get<std::uint32_t>();  // channel_count
        r.get<std::uint32_t>();  // attachment_count
        r.get<std::uint32_t>();  // metadata_count
        stats_chunks = r.get<std::uint32_t>();
        r.get<std::uint64_t>();
        r.get<std::uint64_t>();
        Cursor counts(r.take(r.get<std::uint32_t>()));
        while (counts.ok() && counts.left() > 0) {
          const auto ch = counts.get<std::uint16_t>();
          counts_[ch] = counts.get<std::uint64_t>();
        }
        if (!r.ok() || !counts.ok()) return false;
        have_stats = true;
      }
    }
    // Without statistics the counts are unknown; without chunk indexes for every chunk (or with
    // messages outside chunks) only a scan finds every message.
    if (!have_stats || stats_chunks != units_.size()) return false;
    if (units_.empty() && stats_messages > 0) return false;
    std::stable_sort(units_.begin(), units_.end(), [](const Unit& a, const Unit& b) {
      return a.start_ns != b.start_ns ? a.start_ns < b.start_ns : a.offset < b.offset;
    });
    return true;
  }

  // The records of a chunk's content: definitions and message counts. Empty on success.
  std::string scan_chunk_records(std::span<const std::uint8_t> records) {
    Cursor c(records);
    while (c.left() > 0) {
      const auto op = c.get<std::uint8_t>();
      const auto len = c.get<std::uint64_t>();
      const auto content = c.take(len);
      if (!c.ok()) return "a record runs past the end of its chunk";
      if (op == mcap::kSchema || op == mcap::kChannel) {
        if (!definition(op, content)) return "malformed " + hex_op(op) + " record in a chunk";
      } else if (op == mcap::kMessage) {
        Cursor m(content);
        const auto ch = m.get<std::uint16_t>();
        if (!m.ok()) return "malformed message record in a chunk";
        ++counts_[ch];
      }
    }
    return {};
  }

  struct ChunkContent {
    std::vector<std::uint8_t> records;
    std::int64_t start_ns = 0;
  };
  // A chunk record's content -> its decompressed, CRC-checked records.
  static std::expected<ChunkContent, std::string> open_chunk(
      std::span<const std::uint8_t> content) {
    Cursor c(content);
    ChunkContent out;
    out.start_ns = static_cast<std::int64_t>(c.get<std::uint64_t>());
    c.get<std::uint64_t>();  // message_end_time
    const auto uncompressed_size = c.get<std::uint64_t>();
    const auto crc = c.get<std::uint32_t>();
    const std::string compression = c.str();
    const auto records = c.take(c.get<std::uint64_t>());
    if (!c.ok()) return std::unexpected(std::string("malformed chunk header"));
    auto plain = mcap::decompress(compression, records, uncompressed_size);
    if (!plain) return std::unexpected(plain.error());
    if (crc != 0 && mcap::crc32(*plain) != crc) {
      return std::unexpected(std::string("chunk CRC mismatch (damaged chunk)"));
    }
    out.records = std::move(*plain);
    return out;
  }

  // Without a usable summary: every record of the data section once, in file order.
  std::expected<void, std::string> scan() {
    std::uint64_t pos = mcap::kMagic.size();
    std::vector<std::uint8_t> buf;
    while (true) {
      if (pos == size_) {
        tail_error_ = path_ + ": ends at byte " + std::to_string(pos) +
                      " without a footer (truncated MCAP file)";
        return {};
      }
      if (size_ - pos < mcap::kRecordPrefix || !read_at(pos, mcap::kRecordPrefix, buf)) {
        tail_error_ = path_ + ": truncated record at byte " + std::to_string(pos);
        return {};
      }
      Cursor p(buf);
      const auto op = p.get<std::uint8_t>();
      const auto len = p.get<std::uint64_t>();
      const std::uint64_t content_at = pos + mcap::kRecordPrefix;
      if (len > size_ - content_at) {
        tail_error_ = path_ + ": record " + hex_op(op) + " at byte " + std::to_string(pos) +
                      " runs past the end of the file (truncated MCAP file)";
        return {};
      }
      if (op == mcap::kFooter || op == mcap::kDataEnd) return {};
      if (op == mcap::kSchema || op == mcap::kChannel || op == mcap::kMessage ||
          op == mcap::kChunk) {
        if (!read_at(content_at, len, buf)) return std::unexpected(path_ + ": read error");
      }
      Unit u;
      u.offset = pos;
      u.length = len;
      if (op == mcap::kSchema || op == mcap::kChannel) {
        if (!definition(op, buf)) {
          tail_error_ =
              path_ + ": malformed " + hex_op(op) + " record at byte " + std::to_string(pos);
          return {};
        }
      } else if (op == mcap::kMessage) {
        Cursor m(buf);
        const auto ch = m.get<std::uint16_t>();
        m.get<std::uint32_t>();
        u.start_ns = static_cast<std::int64_t>(m.get<std::uint64_t>());
        if (!m.ok()) {
          tail_error_ = path_ + ": malformed message record at byte " + std::to_string(pos);
          return {};
        }
        ++counts_[ch];
        units_.push_back(std::move(u));
      } else if (op == mcap::kChunk) {
        u.chunk = true;
        auto chunk = open_chunk(buf);
        if (chunk) {
          u.start_ns = chunk->start_ns;
          const std::string e = scan_chunk_records(chunk->records);
          if (!e.empty()) u.error = e;
        } else {
          Cursor h(buf);
          u.start_ns = static_cast<std::int64_t>(h.get<std::uint64_t>());
          u.error = chunk.error();
        }
        if (!u.error.empty()) {
          u.error = path_ + ": chunk at byte " + std::to_string(pos) + ": " + u.error;
        }
        units_.push_back(std::move(u));
      }
      pos = content_at + len;
    }
  }

  void build_topics() {
    for (const auto& [id, ch] : channels_) {
      Encoding e = Encoding::kCdr;
      if (ch.message_encoding == "ros1") {
        e = Encoding::kRos1;
      } else if (ch.message_encoding != "cdr") {
        continue;  // JSON, protobuf, ...: not ROS messages; their messages are skipped
      }
      TopicInfo t;
      t.name = ch.topic;
      const auto s = schemas_.find(ch.schema_id);
      t.type = s != schemas_.end() ? s->second : std::string();
      t.encoding = e;
      const auto n = counts_.find(id);
      t.count = n != counts_.end() ? n->second : 0;
      topic_of_channel_[id] = topics_.size();
      topics_.push_back(std::move(t));
    }
    std::stable_sort(units_.begin(), units_.end(),
                     [](const Unit& a, const Unit& b) { return a.start_ns < b.start_ns; });
  }

  // A chunk index's chunk with none of the selected topics need not be read.
  [[nodiscard]] bool needed(const Unit& u) const {
    if (selected_.empty() || u.channels.empty()) return true;
    return std::any_of(u.channels.begin(), u.channels.end(), [&](std::uint16_t ch) {
      const auto t = topic_of_channel_.find(ch);
      return t != topic_of_channel_.end() && wanted(t->second);
    });
  }

  std::expected<void, std::string> load(std::size_t k) {
    const Unit& u = units_[k];
    if (!u.error.empty()) return std::unexpected(u.error);
    if (!needed(u)) return {};
    const std::string where = path_ + ": " + (u.chunk ? "chunk" : "message") + " at byte " +
                              std::to_string(u.offset) + ": ";
    std::vector<std::uint8_t> raw;
    if (!read_at(u.offset, mcap::kRecordPrefix + u.length, raw)) {
      return std::unexpected(where + "cannot be read");
    }
    Cursor p(raw);
    const auto op = p.get<std::uint8_t>();
    if (op != (u.chunk ? mcap::kChunk : mcap::kMessage) || p.get<std::uint64_t>() != u.length) {
      return std::unexpected(where + "no such record there (corrupt index)");
    }
    std::shared_ptr<std::vector<std::uint8_t>> records;
    if (u.chunk) {
      auto chunk = open_chunk(p.rest());
      if (!chunk) return std::unexpected(where + chunk.error());
      ++counters_.chunks;
      records = std::make_shared<std::vector<std::uint8_t>>(std::move(chunk->records));
    } else {
      records = std::make_shared<std::vector<std::uint8_t>>(std::move(raw));
    }
    Cursor c(*records);
    std::size_t index = 0;
    while (c.left() > 0) {
      const auto rop = c.get<std::uint8_t>();
      const auto len = c.get<std::uint64_t>();
      const std::size_t at = c.pos();
      const auto content = c.take(len);
      if (!c.ok()) return std::unexpected(where + "a record runs past its end");
      if (rop != mcap::kMessage) continue;
      Cursor m(content);
      const auto ch = m.get<std::uint16_t>();
      m.get<std::uint32_t>();  // sequence
      const auto log_time = m.get<std::uint64_t>();
      m.get<std::uint64_t>();  // publish_time
      if (!m.ok()) return std::unexpected(where + "malformed message record");
      const auto t = topic_of_channel_.find(ch);
      if (t == topic_of_channel_.end()) {
        ++counters_.skipped_topics;  // a channel without a (ROS) channel record
        continue;
      }
      Pending e;
      e.log_time_ns = static_cast<std::int64_t>(log_time);
      e.unit = k;
      e.index = index++;
      e.topic = t->second;
      e.buffer = records;
      e.offset = at + m.pos();
      e.size = m.left();
      queue_.push(std::move(e));
    }
    return {};
  }

  std::string path_;
  std::ifstream file_;
  std::uint64_t size_ = 0;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, ChannelInfo> channels_;
  std::map<std::uint16_t, std::uint64_t> counts_;
  std::map<std::uint16_t, std::size_t> topic_of_channel_;
  std::vector<TopicInfo> topics_;
  std::vector<Unit> units_;
  std::size_t next_unit_ = 0;
  std::priority_queue<Pending, std::vector<Pending>, Later> queue_;
  std::vector<bool> selected_;
  std::string tail_error_;
  std::string error_;
  BagCounters counters_;
};

}  // namespace

std::expected<std::unique_ptr<BagReader>, std::string> open_mcap_bag(
    const std::filesystem::path& path) {
  auto r = std::make_unique<McapBagReader>();
  if (auto o = r->open(path); !o) return std::unexpected(o.error());
  return r;
}

}  // namespace liod::bag
