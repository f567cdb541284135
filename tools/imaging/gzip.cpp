#include "tools/imaging/gzip.hpp"

#include <algorithm>
#include <string>

#include <zlib.h>

namespace pcnl::imaging {

namespace {

// zlib counts in uInt; feed at most this much per call so sizes above 4 GiB cannot wrap.
constexpr std::size_t kChunk = std::size_t{1} << 30;

uInt chunk(std::size_t left) { return static_cast<uInt>(left < kChunk ? left : kChunk); }

std::string zlib_says(const z_stream& z, int rc) {
  return std::string(z.msg != nullptr ? z.msg : zError(rc));
}

class Inflater {
 public:
  Inflater() {
    if (inflateInit2(&z_, 15 + 32) != Z_OK) throw GzipError("zlib: inflateInit2 failed");
  }
  ~Inflater() { inflateEnd(&z_); }
  Inflater(const Inflater&) = delete;
  Inflater& operator=(const Inflater&) = delete;
  z_stream& z() { return z_; }

 private:
  z_stream z_{};
};

}  // namespace

std::vector<std::uint8_t> gunzip(const std::uint8_t* data, std::size_t size, std::size_t expected) {
  Inflater inf;
  z_stream& z = inf.z();
  // One spare byte: a stream longer than expected fills it and is refused without inflating on.
  // The buffer grows as the stream delivers (a header claiming gigabytes over a few compressed
  // bytes costs nothing before it is refused).
  const std::size_t limit = expected + 1;
  std::vector<std::uint8_t> out(std::min(limit, std::max<std::size_t>(std::size_t{1} << 16, 4 * size)));
  std::size_t in_done = 0, out_done = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (z.avail_in == 0 && in_done < size) {
      z.next_in = const_cast<Bytef*>(data + in_done);  // zlib's API is not const-correct
      z.avail_in = chunk(size - in_done);
      in_done += z.avail_in;
    }
    if (out_done == out.size()) out.resize(std::min(limit, 2 * out.size()));
    z.next_out = out.data() + out_done;
    z.avail_out = chunk(out.size() - out_done);
    const uInt before = z.avail_out;
    rc = inflate(&z, Z_NO_FLUSH);
    out_done += before - z.avail_out;
    if (rc == Z_DATA_ERROR || rc == Z_NEED_DICT || rc == Z_MEM_ERROR || rc == Z_STREAM_ERROR) {
      const std::size_t at = in_done - z.avail_in;
      throw GzipError("damaged gzip stream at compressed byte " + std::to_string(at) + " (zlib: " + zlib_says(z, rc) +
                      ")");
    }
    if (out_done > expected)
      throw GzipError("expected " + std::to_string(expected) + " bytes after inflation, found more");
    if (rc == Z_BUF_ERROR || (rc == Z_OK && z.avail_in == 0 && in_done == size && z.avail_out != 0)) {
      throw GzipError("gzip stream ends early: " + std::to_string(size) + " compressed bytes inflate to " +
                      std::to_string(out_done) + " of " + std::to_string(expected) + " bytes, no trailer");
    }
  }
  const std::size_t used = in_done - z.avail_in;
  if (used != size)
    throw GzipError(std::to_string(size - used) + " bytes follow the gzip stream's end at compressed byte " +
                    std::to_string(used) + "; expected nothing");
  if (out_done != expected)
    throw GzipError("expected " + std::to_string(expected) + " bytes after inflation, found " +
                    std::to_string(out_done));
  out.resize(expected);
  return out;
}

std::vector<std::uint8_t> gzip(const std::uint8_t* data, std::size_t size) {
  z_stream z{};
  if (deflateInit2(&z, kGzipLevel, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw GzipError("zlib: deflateInit2 failed");
  std::vector<std::uint8_t> out(deflateBound(&z, static_cast<uLong>(size)));
  std::size_t in_done = 0, out_done = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (z.avail_in == 0 && in_done < size) {
      z.next_in = const_cast<Bytef*>(data + in_done);
      z.avail_in = chunk(size - in_done);
      in_done += z.avail_in;
    }
    if (out_done == out.size()) out.resize(out.size() * 2 + 64);
    z.next_out = out.data() + out_done;
    z.avail_out = chunk(out.size() - out_done);
    const uInt before = z.avail_out;
    rc = deflate(&z, in_done == size ? Z_FINISH : Z_NO_FLUSH);
    out_done += before - z.avail_out;
    if (rc == Z_STREAM_ERROR) {
      deflateEnd(&z);
      throw GzipError("zlib: deflate failed");
    }
  }
  deflateEnd(&z);
  out.resize(out_done);
  return out;
}

}  // namespace pcnl::imaging
