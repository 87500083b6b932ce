#include "mcap_format.hpp"

#include <lz4frame.h>
#include <zstd.h>

namespace liod::bag::mcap {
namespace {

std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1U) : c >> 1U;
    t[i] = c;
  }
  return t;
}

// Chunks larger than this are refused before anything is allocated (a corrupt size field must
// not take the memory; writers use chunks of a few MiB: the mcap library 768 KiB, liod 4 MiB).
constexpr std::uint64_t kMaxChunkBytes = 256ULL << 20U;

}  // namespace

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = make_crc_table();
  std::uint32_t c = ~crc;
  for (const std::uint8_t b : data) c = table[(c ^ b) & 0xFFU] ^ (c >> 8U);
  return ~c;
}

std::expected<std::vector<std::uint8_t>, std::string> decompress(std::string_view compression,
                                                                 std::span<const std::uint8_t> in,
                                                                 std::uint64_t uncompressed_size) {
  if (uncompressed_size > kMaxChunkBytes) {
    return std::unexpected("chunk of " + std::to_string(uncompressed_size) +
                           " bytes uncompressed: over the 256 MiB limit");
  }
  const auto n = static_cast<std::size_t>(uncompressed_size);
  if (compression.empty()) {
    if (in.size() != n)
      return std::unexpected("uncompressed chunk size does not match its records");
    return std::vector<std::uint8_t>(in.begin(), in.end());
  }
  if (compression == "zstd") {
    // A zstd frame expands at most ~ 32 000 times: a larger claim is corrupt.
    if (n / 32768 > in.size() + 1) return std::unexpected("zstd chunk: implausible size");
    std::vector<std::uint8_t> out(n);
    const std::size_t r = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(r) != 0U) {
      return std::unexpected(std::string("zstd chunk: ") + ZSTD_getErrorName(r));
    }
    if (r != n) return std::unexpected("zstd chunk: decompressed size differs from the header's");
    return out;
  }
  if (compression == "lz4") {
    if (n / 256 > in.size() + 1) return std::unexpected("lz4 chunk: implausible size");
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)) != 0U) {
      return std::unexpected("lz4: no decompression context");
    }
    std::vector<std::uint8_t> out(n);
    std::size_t in_pos = 0;
    std::size_t out_pos = 0;
    std::string error;
    while (true) {
      std::size_t src = in.size() - in_pos;
      std::size_t dst = out.size() - out_pos;
      const std::size_t r =
          LZ4F_decompress(ctx, out.data() + out_pos, &dst, in.data() + in_pos, &src, nullptr);
      if (LZ4F_isError(r) != 0U) {
        error = std::string("lz4 chunk: ") + LZ4F_getErrorName(r);
        break;
      }
      in_pos += src;
      out_pos += dst;
      if (r == 0) break;  // the frame is complete
      if (src == 0 && dst == 0) {
        error = "lz4 chunk: truncated frame or size mismatch";
        break;
      }
    }
    LZ4F_freeDecompressionContext(ctx);
    if (!error.empty()) return std::unexpected(error);
    if (out_pos != n)
      return std::unexpected("lz4 chunk: decompressed size differs from the header's");
    return out;
  }
  return std::unexpected("chunk compression '" + std::string(compression) +
                         "' is not supported (\"\", zstd, lz4)");
}

std::expected<std::vector<std::uint8_t>, std::string> compress(std::string_view compression,
                                                               std::span<const std::uint8_t> in) {
  if (compression.empty()) return std::vector<std::uint8_t>(in.begin(), in.end());
  if (compression == "zstd") {
    std::vector<std::uint8_t> out(ZSTD_compressBound(in.size()));
    const std::size_t r = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
    if (ZSTD_isError(r) != 0U) return std::unexpected(std::string("zstd: ") + ZSTD_getErrorName(r));
    out.resize(r);
    return out;
  }
  if (compression == "lz4") {
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = in.size();
    std::vector<std::uint8_t> out(LZ4F_compressFrameBound(in.size(), &prefs));
    const std::size_t r = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
    if (LZ4F_isError(r) != 0U) return std::unexpected(std::string("lz4: ") + LZ4F_getErrorName(r));
    out.resize(r);
    return out;
  }
  return std::unexpected("compression '" + std::string(compression) + "' is not supported");
}

}  // namespace liod::bag::mcap
