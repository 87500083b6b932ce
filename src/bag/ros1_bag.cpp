// ROS 1 bag (format 2.0) reader, written from the format's documentation
// (wiki.ros.org/Bags/Format/2.0). A bag is "#ROSBAG V2.0\n" then records; a record is
// uint32 header_len, header (fields: uint32 field_len, "name=value"), uint32 data_len, data. Ops:
// 0x03 bag header (index_pos, conn_count, chunk_count), 0x05 chunk (compression none | bz2 | lz4,
// size = uncompressed size; data = records), 0x07 connection (conn, topic; data = fields topic,
// type, md5sum, message_definition, ...), 0x02 message data (conn, time), 0x04 index data (ver 1,
// conn, count; data = count x (time, uint32 offset into the uncompressed chunk)), 0x06 chunk
// info (ver 1, chunk_pos, start_time, end_time, count; data = count x (conn, messages)).
// Times are uint32 sec + uint32 nsec, little endian.
//
// The index (connections and chunk infos at index_pos, an index data record after each chunk)
// gives every message's time and place: messages leave in time order across chunks (a merge over
// the chunks by start time), and only chunks holding a selected topic are decompressed, one at a
// time (more only while chunks overlap in time). A bag without index (index_pos 0: a recording
// that was not closed) is scanned once, chunk by chunk, to build the same tables.

#include <bzlib.h>
#include <lz4frame.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <queue>
#include <span>
#include <string_view>

#include "readers.hpp"

namespace liod::bag {
namespace {

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
constexpr std::uint8_t kOpMessage = 0x02;
constexpr std::uint8_t kOpBagHeader = 0x03;
constexpr std::uint8_t kOpIndex = 0x04;
constexpr std::uint8_t kOpChunk = 0x05;
constexpr std::uint8_t kOpChunkInfo = 0x06;
constexpr std::uint8_t kOpConnection = 0x07;
/// Sanity bound of one record's header or a chunk's uncompressed size (corrupt lengths).
constexpr std::uint64_t kMaxHeader = 1U << 24;
/// Chunks declaring more than this uncompressed are refused before anything is allocated:
/// rosbag writes 768 KiB chunks by default (--chunksize), so 256 MiB is far beyond real bags and
/// keeps a corrupt size field from taking the memory.
constexpr std::uint64_t kMaxChunk = 256ULL << 20;
/// An LZ4 frame expands at most about 255 times (plus its headers).
constexpr std::uint64_t kMaxLz4Ratio = 255;

std::uint32_t le32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, 4);
  return v;
}
std::uint64_t le64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  std::memcpy(&v, p, 8);
  return v;
}
std::int64_t ros_time(const std::uint8_t* p) {
  return static_cast<std::int64_t>(le32(p)) * 1'000'000'000 +
         static_cast<std::int64_t>(le32(p + 4));
}

/// A record's header fields by name.
class Fields {
 public:
  static std::optional<Fields> parse(std::span<const std::uint8_t> h) {
    Fields f;
    std::size_t p = 0;
    while (p < h.size()) {
      if (h.size() - p < 4) return std::nullopt;
      const std::uint32_t n = le32(h.data() + p);
      p += 4;
      if (n > h.size() - p) return std::nullopt;
      const std::string_view s(reinterpret_cast<const char*>(h.data() + p), n);
      p += n;
      const auto eq = s.find('=');
      if (eq == std::string_view::npos) return std::nullopt;
      f.f_[std::string(s.substr(0, eq))] = s.substr(eq + 1);
    }
    return f;
  }
  [[nodiscard]] std::optional<std::string_view> get(const std::string& name) const {
    auto it = f_.find(name);
    if (it == f_.end()) return std::nullopt;
    return it->second;
  }
  [[nodiscard]] std::optional<std::uint8_t> op() const {
    auto v = get("op");
    if (!v || v->size() != 1) return std::nullopt;
    return static_cast<std::uint8_t>((*v)[0]);
  }
  [[nodiscard]] std::optional<std::uint32_t> u32(const std::string& name) const {
    auto v = get(name);
    if (!v || v->size() != 4) return std::nullopt;
    return le32(reinterpret_cast<const std::uint8_t*>(v->data()));
  }
  [[nodiscard]] std::optional<std::uint64_t> u64(const std::string& name) const {
    auto v = get(name);
    if (!v || v->size() != 8) return std::nullopt;
    return le64(reinterpret_cast<const std::uint8_t*>(v->data()));
  }
  [[nodiscard]] std::optional<std::int64_t> time(const std::string& name) const {
    auto v = get(name);
    if (!v || v->size() != 8) return std::nullopt;
    return ros_time(reinterpret_cast<const std::uint8_t*>(v->data()));
  }

 private:
  std::map<std::string, std::string_view, std::less<>> f_;
};

/// One record: its header bytes (the Fields view into them) and data.
struct Record {
  std::vector<std::uint8_t> header;
  Fields fields;
  std::uint64_t data_pos = 0;  ///< file offset of the data
  std::uint32_t data_len = 0;
  std::uint64_t end = 0;  ///< file offset after the record
};

/// One record parsed out of a memory block (a chunk's records).
struct MemRecord {
  Fields fields;
  std::span<const std::uint8_t> data;
  std::size_t end = 0;
};

std::expected<MemRecord, std::string> parse_mem_record(std::span<const std::uint8_t> block,
                                                       std::size_t pos) {
  if (pos > block.size() || block.size() - pos < 4) {
    return std::unexpected("record header length cut off");
  }
  const std::uint32_t hl = le32(block.data() + pos);
  pos += 4;
  if (hl > block.size() - pos || block.size() - pos - hl < 4) {
    return std::unexpected("record header cut off");
  }
  auto f = Fields::parse(block.subspan(pos, hl));
  if (!f) return std::unexpected("malformed record header");
  pos += hl;
  const std::uint32_t dl = le32(block.data() + pos);
  pos += 4;
  if (dl > block.size() - pos) return std::unexpected("record data cut off");
  MemRecord r{std::move(*f), block.subspan(pos, dl), pos + dl};
  return r;
}

struct Connection {
  std::string topic;
  std::string type;
  std::string definition;
};

struct IndexEntry {
  std::int64_t time_ns = 0;
  std::uint32_t offset = 0;  ///< of the message data record in the uncompressed chunk
  std::uint32_t conn = 0;
};

struct Chunk {
  std::uint64_t pos = 0;  ///< file offset of the chunk record
  std::int64_t start_ns = 0;
  std::int64_t end_ns = 0;
  std::map<std::uint32_t, std::uint32_t> counts;  ///< messages per connection
  std::vector<IndexEntry> entries;                ///< time order; empty until needed (indexed)
  bool entries_loaded = false;
};

std::expected<std::vector<std::uint8_t>, std::string> decompress(std::string_view compression,
                                                                 std::span<const std::uint8_t> in,
                                                                 std::uint32_t size) {
  // The declared size is checked against what the data can give before it is allocated.
  if (compression == "none" && in.size() != size) {
    return std::unexpected("plain chunk size differs from its data");
  }
  if (compression == "lz4" && size > kMaxLz4Ratio * in.size() + 65536) {
    return std::unexpected("lz4 chunk declares " + std::to_string(size) + " bytes from " +
                           std::to_string(in.size()) + ": more than LZ4 can expand to");
  }
  std::vector<std::uint8_t> out(size);
  if (compression == "none") {
    std::copy(in.begin(), in.end(), out.begin());
    return out;
  }
  if (compression == "bz2") {
    unsigned int n = size;
    const int rc =
        BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &n,
                                   const_cast<char*>(reinterpret_cast<const char*>(in.data())),
                                   static_cast<unsigned int>(in.size()), 0, 0);
    if (rc != BZ_OK || n != size) {
      return std::unexpected("bz2 chunk does not decompress (bzlib error " + std::to_string(rc) +
                             ")");
    }
    return out;
  }
  if (compression == "lz4") {  // roslz4 writes the LZ4 frame format
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
      return std::unexpected("lz4: no decompression context");
    }
    std::size_t in_pos = 0;
    std::size_t out_pos = 0;
    std::size_t rc = 1;
    while (rc != 0 && in_pos < in.size()) {
      std::size_t src = in.size() - in_pos;
      std::size_t dst = out.size() - out_pos;
      rc = LZ4F_decompress(ctx, out.data() + out_pos, &dst, in.data() + in_pos, &src, nullptr);
      if (LZ4F_isError(rc)) break;
      in_pos += src;
      out_pos += dst;
      if (src == 0 && dst == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (LZ4F_isError(rc)) {
      return std::unexpected(std::string("lz4 chunk does not decompress: ") +
                             LZ4F_getErrorName(rc));
    }
    if (out_pos != size) return std::unexpected("lz4 chunk decompresses to another size");
    return out;
  }
  return std::unexpected("chunk compression '" + std::string(compression) +
                         "' is not none, bz2 or lz4");
}

class Ros1BagReader final : public BagReader {
 public:
  static std::expected<std::unique_ptr<BagReader>, std::string> open(
      const std::filesystem::path& path) {
    auto r = std::unique_ptr<Ros1BagReader>(new Ros1BagReader());
    r->name_ = path.string();
    r->file_.open(path, std::ios::binary);
    if (!r->file_) return std::unexpected(r->name_ + ": cannot open");
    r->file_.seekg(0, std::ios::end);
    r->size_ = static_cast<std::uint64_t>(r->file_.tellg());
    if (auto ok = r->load(); !ok) return std::unexpected(r->name_ + ": " + ok.error());
    return r;
  }

  [[nodiscard]] const std::vector<TopicInfo>& topics() const override { return topics_; }
  void select(const std::vector<std::size_t>& topics) override {
    selected_.assign(topics_.size(), false);
    for (std::size_t t : topics) {
      if (t < selected_.size()) selected_[t] = true;
    }
  }
  std::expected<bool, std::string> next(BagMessage& out) override {
    if (!error_.empty()) return std::unexpected(error_);
    while (true) {
      // Open every chunk that may hold a message earlier than the earliest pending one.
      while (next_chunk_ < order_.size()) {
        Chunk& c = chunks_[order_[next_chunk_]];
        if (!heap_.empty() && heap_.top().entry.time_ns < c.start_ns) break;
        ++next_chunk_;
        if (!wanted(c)) continue;
        if (auto ok = open_chunk(order_[next_chunk_ - 1]); !ok) return fail(ok.error());
      }
      if (heap_.empty()) {
        if (!deferred_error_.empty()) return fail(deferred_error_);
        return false;
      }
      const Pending p = heap_.top();
      heap_.pop();
      const std::size_t topic = conn_topic_.at(p.entry.conn);
      OpenChunk& oc = open_.at(p.chunk);
      --oc.pending;  // the buffer goes (release) after its last entry is copied out
      if (!is_selected(topic)) {
        ++counters_.skipped_topics;
        release(p.chunk);
        continue;
      }
      auto rec = parse_mem_record(oc.data, p.entry.offset);
      if (!rec || rec->fields.op() != kOpMessage) {
        return fail("chunk at " + std::to_string(chunks_[p.chunk].pos) +
                    ": index points at no message record" +
                    (rec ? std::string() : " (" + rec.error() + ")"));
      }
      out.topic = topic;
      out.log_time_ns = p.entry.time_ns;
      out.data.assign(rec->data.begin(), rec->data.end());
      ++counters_.messages;
      release(p.chunk);
      return true;
    }
  }
  [[nodiscard]] BagCounters counters() const override { return counters_; }
  [[nodiscard]] std::string format() const override {
    return indexed_ ? "ros1 bag" : "ros1 bag (unindexed: scanned)";
  }

 private:
  Ros1BagReader() = default;

  struct OpenChunk {
    std::vector<std::uint8_t> data;
    std::size_t pending = 0;
  };
  struct Pending {
    IndexEntry entry;
    std::size_t chunk = 0;
    std::uint64_t seq = 0;  // ties: file order
    bool operator>(const Pending& o) const {
      if (entry.time_ns != o.entry.time_ns) return entry.time_ns > o.entry.time_ns;
      return seq > o.seq;
    }
  };

  std::unexpected<std::string> fail(std::string e) {
    error_ = name_ + ": " + e + " (the messages returned before are valid)";
    return std::unexpected(error_);
  }
  [[nodiscard]] bool is_selected(std::size_t topic) const {
    return selected_.empty() || (topic < selected_.size() && selected_[topic]);
  }
  [[nodiscard]] bool wanted(const Chunk& c) const {
    for (const auto& [conn, n] : c.counts) {
      auto it = conn_topic_.find(conn);
      if (n > 0 && it != conn_topic_.end() && is_selected(it->second)) return true;
    }
    return false;
  }
  void release(std::size_t chunk) {
    auto it = open_.find(chunk);
    if (it != open_.end() && it->second.pending == 0) open_.erase(it);
  }

  /// Reads the record at `pos` of the file (its data not read).
  std::expected<Record, std::string> read_record(std::uint64_t pos) {
    Record r;
    if (pos > size_ || size_ - pos < 8) return std::unexpected("record cut off at " + at(pos));
    std::uint8_t b[4];
    if (!read_at(pos, b, 4)) return std::unexpected("read error at " + at(pos));
    const std::uint32_t hl = le32(b);
    if (hl > kMaxHeader || hl > size_ - pos - 8) {
      return std::unexpected("record header cut off or corrupt at " + at(pos));
    }
    r.header.resize(hl);
    if (!read_at(pos + 4, r.header.data(), hl) || !read_at(pos + 4 + hl, b, 4)) {
      return std::unexpected("read error at " + at(pos));
    }
    auto f = Fields::parse(r.header);
    if (!f || !f->op()) return std::unexpected("malformed record header at " + at(pos));
    r.fields = std::move(*f);
    r.data_len = le32(b);
    r.data_pos = pos + 8 + hl;
    if (r.data_len > size_ - r.data_pos)
      return std::unexpected("record data cut off at " + at(pos));
    r.end = r.data_pos + r.data_len;
    return r;
  }
  std::expected<std::vector<std::uint8_t>, std::string> read_data(const Record& r) {
    std::vector<std::uint8_t> d(r.data_len);
    if (!read_at(r.data_pos, d.data(), d.size())) {
      return std::unexpected("read error at " + at(r.data_pos));
    }
    return d;
  }
  bool read_at(std::uint64_t pos, std::uint8_t* dst, std::size_t n) {
    file_.clear();
    file_.seekg(static_cast<std::streamoff>(pos));
    file_.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(n));
    return static_cast<std::size_t>(file_.gcount()) == n;
  }
  static std::string at(std::uint64_t pos) { return "byte " + std::to_string(pos); }

  std::expected<void, std::string> add_connection(const Fields& h,
                                                  std::span<const std::uint8_t> data) {
    auto conn = h.u32("conn");
    auto topic = h.get("topic");
    auto body = Fields::parse(data);
    if (!conn || !topic || !body) return std::unexpected("malformed connection record");
    Connection c;
    c.topic = std::string(*topic);
    c.type = std::string(body->get("type").value_or(""));
    c.definition = std::string(body->get("message_definition").value_or(""));
    if (c.type.empty())
      return std::unexpected("connection " + std::to_string(*conn) + " has no type");
    if (conns_.contains(*conn)) return {};
    std::size_t t = 0;
    while (t < topics_.size() && topics_[t].name != c.topic) ++t;
    if (t == topics_.size()) {
      TopicInfo info;
      info.name = c.topic;
      info.type = c.type;
      info.encoding = Encoding::kRos1;
      topics_.push_back(info);
      definitions_.push_back(c.definition);
    }
    conn_topic_[*conn] = t;
    conns_[*conn] = std::move(c);
    return {};
  }

  std::expected<void, std::string> load() {
    std::string magic(kMagic.size(), '\0');
    if (!read_at(0, reinterpret_cast<std::uint8_t*>(magic.data()), magic.size()) ||
        magic != kMagic) {
      if (magic.rfind("#ROSBAG V", 0) == 0) {
        return std::unexpected("ROS bag version " + magic.substr(9, 3) +
                               ": only format 2.0 is read");
      }
      return std::unexpected("not a ROS 1 bag (no \"#ROSBAG V2.0\" line)");
    }
    auto hdr = read_record(kMagic.size());
    if (!hdr) return std::unexpected("bag header: " + hdr.error());
    if (hdr->fields.op() != kOpBagHeader)
      return std::unexpected("first record is not the bag header");
    const std::uint64_t index_pos = hdr->fields.u64("index_pos").value_or(0);
    const std::uint64_t first = hdr->end;
    if (index_pos != 0 && index_pos < size_) {
      if (auto ok = load_index(index_pos); ok) {
        indexed_ = true;
      } else {
        std::fprintf(stderr, "liod bag: %s: index unreadable (%s): scanning the bag\n",
                     name_.c_str(), ok.error().c_str());
        reset_tables();
      }
    }
    if (!indexed_) {
      if (index_pos == 0) {
        std::fprintf(stderr,
                     "liod bag: %s: unindexed bag (index_pos 0: the recording was not closed): "
                     "scanning it\n",
                     name_.c_str());
      }
      if (auto ok = scan(first); !ok) return ok;
    }
    order_.resize(chunks_.size());
    for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = i;
    std::stable_sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) {
      return chunks_[a].start_ns < chunks_[b].start_ns;
    });
    for (const Chunk& c : chunks_) {
      for (const auto& [conn, n] : c.counts) {
        auto it = conn_topic_.find(conn);
        if (it != conn_topic_.end()) topics_[it->second].count += n;
      }
    }
    return {};
  }
  void reset_tables() {
    topics_.clear();
    definitions_.clear();
    conns_.clear();
    conn_topic_.clear();
    chunks_.clear();
  }

  /// Connections and chunk infos after index_pos.
  std::expected<void, std::string> load_index(std::uint64_t pos) {
    while (pos < size_) {
      auto r = read_record(pos);
      if (!r) return std::unexpected(r.error());
      auto data = read_data(*r);
      if (!data) return std::unexpected(data.error());
      const std::uint8_t op = *r->fields.op();
      if (op == kOpConnection) {
        if (auto ok = add_connection(r->fields, *data); !ok) return ok;
      } else if (op == kOpChunkInfo) {
        Chunk c;
        auto cp = r->fields.u64("chunk_pos");
        auto st = r->fields.time("start_time");
        auto en = r->fields.time("end_time");
        auto n = r->fields.u32("count");
        if (!cp || !st || !en || !n || data->size() != std::uint64_t{*n} * 8) {
          return std::unexpected("malformed chunk info at " + at(pos));
        }
        c.pos = *cp;
        c.start_ns = *st;
        c.end_ns = *en;
        for (std::uint32_t i = 0; i < *n; ++i) {
          c.counts[le32(data->data() + 8 * i)] += le32(data->data() + 8 * i + 4);
        }
        chunks_.push_back(std::move(c));
      }
      pos = r->end;
    }
    return {};
  }

  /// The unindexed path: every record from `pos` on, each chunk decompressed once to read its
  /// connections and message times. A damaged record ends the scan: what came before is kept and
  /// next() reports the damage after it.
  std::expected<void, std::string> scan(std::uint64_t pos) {
    while (pos < size_) {
      auto r = read_record(pos);
      if (!r) {
        deferred_error_ = r.error();
        return {};
      }
      const std::uint8_t op = *r->fields.op();
      if (op == kOpConnection) {
        auto data = read_data(*r);
        if (!data) return std::unexpected(data.error());
        if (auto ok = add_connection(r->fields, *data); !ok) return ok;
      } else if (op == kOpChunk) {
        Chunk c;
        c.pos = pos;
        auto d = chunk_data(*r);
        if (!d) {
          deferred_error_ = d.error();
          return {};
        }
        std::size_t p = 0;
        while (p < d->size()) {
          auto m = parse_mem_record(*d, p);
          if (!m) {
            deferred_error_ = "chunk at " + at(pos) + ": " + m.error();
            break;
          }
          const auto mop = m->fields.op();
          if (mop == kOpConnection) {
            if (auto ok = add_connection(m->fields, m->data); !ok) return ok;
          } else if (mop == kOpMessage) {
            auto conn = m->fields.u32("conn");
            auto t = m->fields.time("time");
            if (conn && t) {
              c.entries.push_back({*t, static_cast<std::uint32_t>(p), *conn});
              ++c.counts[*conn];
            }
          }
          p = m->end;
        }
        finish_entries(c);
        chunks_.push_back(std::move(c));
        if (!deferred_error_.empty()) return {};
      }
      pos = r->end;
    }
    return {};
  }
  static void finish_entries(Chunk& c) {
    std::stable_sort(
        c.entries.begin(), c.entries.end(),
        [](const IndexEntry& a, const IndexEntry& b) { return a.time_ns < b.time_ns; });
    c.entries_loaded = true;
    if (!c.entries.empty()) {
      c.start_ns = c.entries.front().time_ns;
      c.end_ns = c.entries.back().time_ns;
    }
  }

  std::expected<std::vector<std::uint8_t>, std::string> chunk_data(const Record& r) {
    if (r.fields.op() != kOpChunk) return std::unexpected("no chunk record at " + at(r.data_pos));
    auto comp = r.fields.get("compression");
    auto size = r.fields.u32("size");
    if (!comp || !size) return std::unexpected("malformed chunk header before " + at(r.data_pos));
    if (*size > kMaxChunk) {
      return std::unexpected("chunk of " + std::to_string(*size) +
                             " bytes (more than 256 MiB) at " + at(r.data_pos));
    }
    auto raw = read_data(r);
    if (!raw) return raw;
    auto d = decompress(*comp, *raw, *size);
    if (!d) return std::unexpected("chunk before " + at(r.data_pos) + ": " + d.error());
    ++counters_.chunks;
    return d;
  }

  /// Decompresses chunk `i` and queues its entries (from the index data records after it).
  std::expected<void, std::string> open_chunk(std::size_t i) {
    Chunk& c = chunks_[i];
    auto r = read_record(c.pos);
    if (!r) return std::unexpected(r.error());
    if (!c.entries_loaded) {
      std::uint64_t p = r->end;
      while (p < size_) {
        auto ir = read_record(p);
        if (!ir) return std::unexpected(ir.error());
        if (ir->fields.op() != kOpIndex) break;
        auto conn = ir->fields.u32("conn");
        auto n = ir->fields.u32("count");
        auto data = read_data(*ir);
        if (!data) return std::unexpected(data.error());
        if (!conn || !n || data->size() != std::uint64_t{*n} * 12) {
          return std::unexpected("malformed index data at " + at(p));
        }
        for (std::uint32_t k = 0; k < *n; ++k) {
          const std::uint8_t* e = data->data() + 12 * k;
          c.entries.push_back({ros_time(e), le32(e + 8), *conn});
        }
        p = ir->end;
      }
      finish_entries(c);
    }
    auto d = chunk_data(*r);
    if (!d) return std::unexpected(d.error());
    OpenChunk& oc = open_[i];
    oc.data = std::move(*d);
    for (const IndexEntry& e : c.entries) {
      auto it = conn_topic_.find(e.conn);
      if (it == conn_topic_.end()) continue;  // a connection the index does not name
      if (!is_selected(it->second)) {
        ++counters_.skipped_topics;
        continue;
      }
      heap_.push({e, i, seq_++});
      ++oc.pending;
    }
    if (oc.pending == 0) open_.erase(i);
    if (indexed_) c.entries = {};  // the index data are read again should the chunk be reopened
    c.entries_loaded = !indexed_;
    return {};
  }

  std::string name_;
  std::ifstream file_;
  std::uint64_t size_ = 0;
  bool indexed_ = false;
  std::vector<TopicInfo> topics_;
  std::vector<std::string> definitions_;
  std::map<std::uint32_t, Connection> conns_;
  std::map<std::uint32_t, std::size_t> conn_topic_;
  std::vector<Chunk> chunks_;
  std::vector<std::size_t> order_;  // chunks by start time
  std::size_t next_chunk_ = 0;
  std::map<std::size_t, OpenChunk> open_;
  std::priority_queue<Pending, std::vector<Pending>, std::greater<>> heap_;
  std::uint64_t seq_ = 0;
  std::vector<bool> selected_;
  BagCounters counters_;
  std::string error_;
  std::string deferred_error_;  // a damaged tail found by the scan: reported after what precedes
};

}  // namespace

std::expected<std::unique_ptr<BagReader>, std::string> open_ros1_bag(
    const std::filesystem::path& path) {
  return Ros1BagReader::open(path);
}

}  // namespace liod::bag
