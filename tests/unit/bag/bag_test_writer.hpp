#pragma once
/// @file bag_test_writer.hpp
/// Test helpers: a serializer of ROS messages in either encoding (ROS 1 packed, CDR little or big
/// endian with alignment) and a small ROS 1 bag (format 2.0) writer with none / bz2 / lz4 chunks,
/// with or without its index. Written from the format's documentation, independent of the reader.

#include <bzlib.h>
#include <lz4frame.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "liod/bag/bag.hpp"

namespace liod::test_support {

class MsgWriter {
 public:
  explicit MsgWriter(bag::Encoding e, bool big_endian = false) : e_(e), be_(big_endian) {
    if (e_ == bag::Encoding::kCdr) {
      b_ = {0x00, static_cast<std::uint8_t>(big_endian ? 0x00 : 0x01), 0x00, 0x00};
    }
  }
  template <typename T>
  MsgWriter& prim(T v) {
    align(sizeof(T));
    std::uint8_t tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));
    if (be_) {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(tmp[i], tmp[sizeof(T) - 1 - i]);
    }
    b_.insert(b_.end(), tmp, tmp + sizeof(T));
    return *this;
  }
  MsgWriter& u8(std::uint8_t v) { return prim(v); }
  MsgWriter& u32(std::uint32_t v) { return prim(v); }
  MsgWriter& u64(std::uint64_t v) { return prim(v); }
  MsgWriter& f32(float v) { return prim(v); }
  MsgWriter& f64(double v) { return prim(v); }
  MsgWriter& string(const std::string& s) {
    const bool cdr = e_ == bag::Encoding::kCdr;
    u32(static_cast<std::uint32_t>(s.size() + (cdr ? 1 : 0)));
    b_.insert(b_.end(), s.begin(), s.end());
    if (cdr) b_.push_back(0);
    return *this;
  }
  MsgWriter& stamp(std::int64_t ns) {
    if (e_ == bag::Encoding::kRos1) {
      u32(static_cast<std::uint32_t>(ns / 1'000'000'000));
    } else {
      prim(static_cast<std::int32_t>(ns / 1'000'000'000));
    }
    return u32(static_cast<std::uint32_t>(ns % 1'000'000'000));
  }
  MsgWriter& header(std::int64_t stamp_ns, const std::string& frame) {
    if (e_ == bag::Encoding::kRos1) u32(0);
    return stamp(stamp_ns).string(frame);
  }
  MsgWriter& raw(const std::vector<std::uint8_t>& d) {
    b_.insert(b_.end(), d.begin(), d.end());
    return *this;
  }
  MsgWriter& byte_array(const std::vector<std::uint8_t>& d) {
    u32(static_cast<std::uint32_t>(d.size()));
    return raw(d);
  }
  [[nodiscard]] const std::vector<std::uint8_t>& bytes() const { return b_; }

 private:
  void align(std::size_t n) {
    if (e_ != bag::Encoding::kCdr) return;
    while ((b_.size() - 4) % n != 0) b_.push_back(0);
  }
  bag::Encoding e_;
  bool be_;
  std::vector<std::uint8_t> b_;
};

/// One cloud field: name, datatype (1..8), size in bytes.
struct CloudField {
  std::string name;
  std::uint8_t datatype;
};
inline std::size_t datatype_size(std::uint8_t t) {
  constexpr std::size_t s[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
  return s[t];
}

/// A sensor_msgs/PointCloud2 of one row; `values[i][f]` is point i's field f (written as the
/// field's datatype).
inline std::vector<std::uint8_t> make_cloud(bag::Encoding e, std::int64_t stamp_ns,
                                            const std::vector<CloudField>& fields,
                                            const std::vector<std::vector<double>>& values,
                                            bool big_endian = false) {
  std::vector<std::uint32_t> offsets;
  std::uint32_t step = 0;
  for (const CloudField& f : fields) {
    offsets.push_back(step);
    step += static_cast<std::uint32_t>(datatype_size(f.datatype));
  }
  std::vector<std::uint8_t> data;
  for (const auto& v : values) {
    for (std::size_t f = 0; f < fields.size(); ++f) {
      std::uint8_t tmp[8];
      const double x = v[f];
      switch (fields[f].datatype) {
        case 1: {
          auto y = static_cast<std::int8_t>(x);
          std::memcpy(tmp, &y, 1);
          break;
        }
        case 2: {
          auto y = static_cast<std::uint8_t>(x);
          std::memcpy(tmp, &y, 1);
          break;
        }
        case 3: {
          auto y = static_cast<std::int16_t>(x);
          std::memcpy(tmp, &y, 2);
          break;
        }
        case 4: {
          auto y = static_cast<std::uint16_t>(x);
          std::memcpy(tmp, &y, 2);
          break;
        }
        case 5: {
          auto y = static_cast<std::int32_t>(x);
          std::memcpy(tmp, &y, 4);
          break;
        }
        case 6: {
          auto y = static_cast<std::uint32_t>(x);
          std::memcpy(tmp, &y, 4);
          break;
        }
        case 7: {
          auto y = static_cast<float>(x);
          std::memcpy(tmp, &y, 4);
          break;
        }
        default:
          std::memcpy(tmp, &x, 8);
          break;
      }
      const std::size_t n = datatype_size(fields[f].datatype);
      // tmp holds the host's byte order; the message's is is_bigendian.
      if (big_endian != (std::endian::native == std::endian::big)) {
        for (std::size_t i = 0; i < n / 2; ++i) std::swap(tmp[i], tmp[n - 1 - i]);
      }
      data.insert(data.end(), tmp, tmp + n);
    }
  }
  MsgWriter w(e);
  w.header(stamp_ns, "lidar").u32(1).u32(static_cast<std::uint32_t>(values.size()));
  w.u32(static_cast<std::uint32_t>(fields.size()));
  for (std::size_t f = 0; f < fields.size(); ++f) {
    w.string(fields[f].name).u32(offsets[f]).u8(fields[f].datatype).u32(1);
  }
  w.u8(big_endian ? 1 : 0).u32(step).u32(static_cast<std::uint32_t>(step * values.size()));
  w.byte_array(data).u8(1);
  return w.bytes();
}

/// sensor_msgs/Imu.
inline std::vector<std::uint8_t> make_imu(bag::Encoding e, std::int64_t stamp_ns,
                                          const double gyro[3], const double accel[3]) {
  MsgWriter w(e);
  w.header(stamp_ns, "imu");
  w.f64(0).f64(0).f64(0).f64(1);
  for (int i = 0; i < 9; ++i) w.f64(0);
  for (int i = 0; i < 3; ++i) w.f64(gyro[i]);
  for (int i = 0; i < 9; ++i) w.f64(0);
  for (int i = 0; i < 3; ++i) w.f64(accel[i]);
  for (int i = 0; i < 9; ++i) w.f64(0);
  return w.bytes();
}

/// A ROS 1 bag writer: add connections and messages (in any order), then write().
class Ros1BagWriter {
 public:
  std::uint32_t add_connection(const std::string& topic, const std::string& type,
                               const std::string& definition = "") {
    const auto id = static_cast<std::uint32_t>(conns_.size());
    conns_.push_back({topic, type, definition});
    return id;
  }
  void add(std::uint32_t conn, std::int64_t time_ns, std::vector<std::uint8_t> data) {
    msgs_.push_back({conn, time_ns, std::move(data)});
  }
  /// `compression` none | bz2 | lz4; `per_chunk` messages per chunk (in add() order);
  /// `indexed` false leaves index_pos 0 and writes neither index data nor the index section.
  bool write(const std::string& path, const std::string& compression = "none",
             std::size_t per_chunk = 1000, bool indexed = true) const {
    std::vector<std::uint8_t> f(kMagic, kMagic + 13);
    const std::size_t header_at = f.size();
    put_record(f,
               {{"op", {3}},
                {"index_pos", le(std::uint64_t{0})},
                {"conn_count", le(static_cast<std::uint32_t>(conns_.size()))},
                {"chunk_count", le(std::uint32_t{0})}},
               std::vector<std::uint8_t>(4000 - 4, ' '));
    struct Info {
      std::uint64_t pos;
      std::int64_t start, end;
      std::map<std::uint32_t, std::uint32_t> counts;
    };
    std::vector<Info> infos;
    for (std::size_t first = 0; first < msgs_.size(); first += per_chunk) {
      std::vector<std::uint8_t> chunk;
      std::map<std::uint32_t, std::vector<std::pair<std::int64_t, std::uint32_t>>> index;
      Info info{f.size(), INT64_MAX, INT64_MIN, {}};
      std::map<std::uint32_t, bool> conn_written;
      for (std::size_t i = first; i < std::min(msgs_.size(), first + per_chunk); ++i) {
        const Msg& m = msgs_[i];
        if (!conn_written[m.conn]) {
          put_connection(chunk, m.conn);
          conn_written[m.conn] = true;
        }
        index[m.conn].push_back({m.time, static_cast<std::uint32_t>(chunk.size())});
        put_record(chunk, {{"op", {2}}, {"conn", le(m.conn)}, {"time", time(m.time)}}, m.data);
        info.start = std::min(info.start, m.time);
        info.end = std::max(info.end, m.time);
        ++info.counts[m.conn];
      }
      put_record(f,
                 {{"op", {5}},
                  {"compression", str(compression)},
                  {"size", le(static_cast<std::uint32_t>(chunk.size()))}},
                 compress(compression, chunk));
      if (indexed) {
        for (const auto& [conn, entries] : index) {
          std::vector<std::uint8_t> d;
          for (const auto& [t, off] : entries) {
            append(d, time(t));
            append(d, le(off));
          }
          put_record(f,
                     {{"op", {4}},
                      {"ver", le(std::uint32_t{1})},
                      {"conn", le(conn)},
                      {"count", le(static_cast<std::uint32_t>(entries.size()))}},
                     d);
        }
      }
      infos.push_back(std::move(info));
    }
    if (indexed) {
      const std::uint64_t index_pos = f.size();
      for (std::uint32_t c = 0; c < conns_.size(); ++c) put_connection(f, c);
      for (const Info& i : infos) {
        std::vector<std::uint8_t> d;
        for (const auto& [conn, n] : i.counts) {
          append(d, le(conn));
          append(d, le(n));
        }
        put_record(f,
                   {{"op", {6}},
                    {"ver", le(std::uint32_t{1})},
                    {"chunk_pos", le(i.pos)},
                    {"start_time", time(i.start)},
                    {"end_time", time(i.end)},
                    {"count", le(static_cast<std::uint32_t>(i.counts.size()))}},
                   d);
      }
      // index_pos is the bag header's second field: after header_len, "op" field (4 + 4 bytes),
      // its own length and name.
      const std::size_t at = header_at + 4 + 8 + 4 + 10;
      const auto v = le(index_pos);
      std::copy(v.begin(), v.end(), f.begin() + static_cast<std::ptrdiff_t>(at));
    }
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
    return static_cast<bool>(out);
  }

 private:
  static constexpr char kMagic[] = "#ROSBAG V2.0\n";
  struct Conn {
    std::string topic, type, definition;
  };
  struct Msg {
    std::uint32_t conn;
    std::int64_t time;
    std::vector<std::uint8_t> data;
  };
  using FieldList = std::vector<std::pair<std::string, std::vector<std::uint8_t>>>;
  template <typename T>
  static std::vector<std::uint8_t> le(T v) {
    std::vector<std::uint8_t> b(sizeof(T));
    std::memcpy(b.data(), &v, sizeof(T));
    return b;
  }
  static std::vector<std::uint8_t> str(const std::string& s) { return {s.begin(), s.end()}; }
  static std::vector<std::uint8_t> time(std::int64_t ns) {
    auto b = le(static_cast<std::uint32_t>(ns / 1'000'000'000));
    append(b, le(static_cast<std::uint32_t>(ns % 1'000'000'000)));
    return b;
  }
  static void append(std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
    a.insert(a.end(), b.begin(), b.end());
  }
  static std::vector<std::uint8_t> fields(const FieldList& l) {
    std::vector<std::uint8_t> h;
    for (const auto& [k, v] : l) {
      append(h, le(static_cast<std::uint32_t>(k.size() + 1 + v.size())));
      append(h, str(k + "="));
      append(h, v);
    }
    return h;
  }
  static void put_record(std::vector<std::uint8_t>& f, const FieldList& header,
                         const std::vector<std::uint8_t>& data) {
    const auto h = fields(header);
    append(f, le(static_cast<std::uint32_t>(h.size())));
    append(f, h);
    append(f, le(static_cast<std::uint32_t>(data.size())));
    append(f, data);
  }
  void put_connection(std::vector<std::uint8_t>& f, std::uint32_t c) const {
    const Conn& k = conns_[c];
    put_record(f, {{"op", {7}}, {"conn", le(c)}, {"topic", str(k.topic)}},
               fields({{"topic", str(k.topic)},
                       {"type", str(k.type)},
                       {"md5sum", str("*")},
                       {"message_definition", str(k.definition)}}));
  }
  static std::vector<std::uint8_t> compress(const std::string& c,
                                            const std::vector<std::uint8_t>& in) {
    if (c == "bz2") {
      std::vector<std::uint8_t> out(in.size() + in.size() / 100 + 700);
      auto n = static_cast<unsigned int>(out.size());
      BZ2_bzBuffToBuffCompress(reinterpret_cast<char*>(out.data()), &n,
                               const_cast<char*>(reinterpret_cast<const char*>(in.data())),
                               static_cast<unsigned int>(in.size()), 9, 0, 30);
      out.resize(n);
      return out;
    }
    if (c == "lz4") {
      std::vector<std::uint8_t> out(LZ4F_compressFrameBound(in.size(), nullptr));
      out.resize(LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr));
      return out;
    }
    return in;
  }
  std::vector<Conn> conns_;
  std::vector<Msg> msgs_;
};

}  // namespace liod::test_support
