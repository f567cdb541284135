// The NRRD writer: fixed header text and gzip level, so one volume always gives the same bytes.
// Geometry at %.17g (reads back bit-exact); in RAS or LAS the vectors are mapped from LPS by
// the same diagonal the reader applies (it is its own inverse). Segments as 3D Slicer writes
// them (keys sorted as its metadata dictionary sorts them), extents computed from the data.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "src/config/format_text.hpp"
#include "tools/imaging/gzip.hpp"
#include "tools/imaging/nrrd_internal.hpp"

namespace pcnl::imaging {

using anatomy::Vec3;
using config::format_text;

namespace {

std::string vec(const Vec3& v) { return format_text("(%.17g,%.17g,%.17g)", v[0], v[1], v[2]); }

std::string escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '\\') out += "\\\\";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

std::string segment_keys(const anatomy::LabelVolume& v) {
  const std::vector<detail::SegmentStats> stats = detail::segment_stats(v);
  std::string h;
  for (std::size_t n = 0; n < v.segments.size(); ++n) {
    const anatomy::Segment& s = v.segments[n];
    const auto& e = stats[n].extent;
    const std::string p = format_text("Segment%zu_", n);
    h += p + format_text("Color:=%.17g %.17g %.17g\n", s.color[0], s.color[1], s.color[2]);
    h += p + format_text("Extent:=%d %d %d %d %d %d\n", e[0], e[1], e[2], e[3], e[4], e[5]);
    h += p + "ID:=" + escape(s.id) + "\n";
    h += p + format_text("LabelValue:=%d\n", s.label_value);
    h += p + format_text("Layer:=%d\n", s.layer);
    h += p + "Name:=" + escape(s.name) + "\n";
    h += p + "Tags:=" + escape(s.tags) + "\n";
  }
  h += "Segmentation_ContainedRepresentationNames:=Binary labelmap|\n";
  h += "Segmentation_MasterRepresentation:=Binary labelmap\n";
  h += "Segmentation_ReferenceImageExtentOffset:=0 0 0\n";
  return h;
}

std::string header(const anatomy::LabelVolume& v, const NrrdWriteOptions& o, const std::string& data_file) {
  const Vec3 m = o.space == NrrdSpace::lps ? Vec3(1, 1, 1) : o.space == NrrdSpace::ras ? Vec3(-1, -1, 1) : Vec3(1, -1, 1);
  const char* space = o.space == NrrdSpace::lps   ? "left-posterior-superior"
                      : o.space == NrrdSpace::ras ? "right-anterior-superior"
                                                  : "left-anterior-superior";
  const bool layered = v.layers > 1;
  const auto& d = v.grid.dims;
  std::string h = "NRRD0004\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n";
  h += o.bytes_per_value == 1 ? "type: unsigned char\n" : "type: unsigned short\n";
  h += format_text("dimension: %d\nspace: %s\n", layered ? 4 : 3, space);
  h += "sizes: " + (layered ? format_text("%d ", v.layers) : std::string()) + format_text("%d %d %d\n", d[0], d[1], d[2]);
  h += std::string("space directions: ") + (layered ? "none " : "");
  for (int a = 0; a < 3; ++a) h += vec(m.asDiagonal() * v.grid.axes.col(a)) + (a < 2 ? " " : "\n");
  h += std::string("kinds: ") + (layered ? "list " : "") + "domain domain domain\n";
  if (o.bytes_per_value > 1) h += o.big_endian ? "endian: big\n" : "endian: little\n";
  h += o.encoding == NrrdEncoding::gzip ? "encoding: gzip\n" : "encoding: raw\n";
  h += "space units: \"mm\" \"mm\" \"mm\"\n";
  h += "space origin: " + vec(m.asDiagonal() * v.grid.origin) + "\n";
  if (!data_file.empty()) h += "data file: " + data_file + "\n";
  if (!v.segments.empty()) h += segment_keys(v);
  return h + "\n";
}

std::vector<std::uint8_t> samples(const anatomy::LabelVolume& v, const NrrdWriteOptions& o, const std::string& path) {
  std::vector<std::uint8_t> out;
  out.reserve(v.values.size() * static_cast<std::size_t>(o.bytes_per_value));
  for (std::size_t e = 0; e < v.values.size(); ++e) {
    const std::uint16_t x = v.values[e];
    if (o.bytes_per_value == 1) {
      if (x > 255) throw NrrdError(path, "write", format_text("value %u at element %zu does not fit uint8", x, e));
      out.push_back(static_cast<std::uint8_t>(x));
    } else {
      const auto lo = static_cast<std::uint8_t>(x & 0xffu), hi = static_cast<std::uint8_t>(x >> 8);
      out.push_back(o.big_endian ? hi : lo);
      out.push_back(o.big_endian ? lo : hi);
    }
  }
  return out;
}

void put(const std::string& path, const std::string& head, const std::vector<std::uint8_t>& body) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    out.write(reinterpret_cast<const char*>(body.data()), static_cast<std::streamsize>(body.size()));
    if (!out) throw NrrdError(path, "write", "cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw NrrdError(path, "write", "cannot rename " + tmp + ": " + ec.message());
}

}  // namespace

void write_nrrd(const anatomy::LabelVolume& v, const std::string& path, const NrrdWriteOptions& o) {
  if (o.bytes_per_value != 1 && o.bytes_per_value != 2)
    throw NrrdError(path, "write", format_text("expected 1 or 2 bytes per value, found %d", o.bytes_per_value));
  if (v.layers < 1 || v.values.size() != v.grid.voxels() * static_cast<std::size_t>(v.layers))
    throw NrrdError(path, "write", format_text("expected %zu values, found %zu",
                                               v.grid.voxels() * static_cast<std::size_t>(std::max(v.layers, 1)), v.values.size()));
  std::vector<std::uint8_t> body = samples(v, o, path);
  if (o.encoding == NrrdEncoding::gzip) body = gzip(body.data(), body.size());
  if (!o.detached) return put(path, header(v, o, ""), body);
  std::string stem = std::filesystem::path(path).filename().string();
  if (stem.size() > 5 && stem.compare(stem.size() - 5, 5, ".nhdr") == 0) stem.resize(stem.size() - 5);
  const std::string data_name = stem + (o.encoding == NrrdEncoding::gzip ? ".raw.gz" : ".raw");
  put((std::filesystem::path(path).parent_path() / data_name).string(), "", body);
  put(path, header(v, o, data_name), {});
}

}  // namespace pcnl::imaging
