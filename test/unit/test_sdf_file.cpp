// The SDF file PCNLSDF1 (specs/imaging-anatomy.md §4.4, tests §7.10): a bit-identical round
// trip through memory and disk (written atomically: no temporary left), and every refusal from
// a mutated copy of a good file — each message names the file and the fault, and a refused
// load leaves the caller's anatomy as it was. Also the storage rules of §4.3: int16 floor and
// f32 floor store values ≤ the true ones, ψ is the floor of min_c (φ_c − m_c).
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/anatomy/sdf_file.hpp"
#include "src/field/field_file.hpp"

namespace pcnl::anatomy {
namespace {

using Bytes = std::vector<std::uint8_t>;

/// An oblique 9 × 7 × 5 grid with three fields: an int16 obstacle, an f32 nearest-rounded
/// display field and the int16 safety field of both.
Sdf example() {
  Sdf s;
  s.grid.dims = {9, 7, 5};
  const Mat3 r = (Eigen::AngleAxisd(0.349, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.61, Vec3::UnitX())).toRotationMatrix();
  s.grid.axes = r * Vec3(0.7, 0.9, 1.6).asDiagonal();
  s.grid.origin = Vec3(-120.25, 33.5, 17.75);
  s.input_hash = 0x9f0c2a1be83d4471ull;
  s.clamp_mm = 40.0;
  s.algorithm = EdtAlgorithm::felzenszwalb_double;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  std::vector<double> a(s.grid.voxels()), b(s.grid.voxels());
  for (auto& v : a) v = u(rng);
  for (auto& v : b) v = u(rng);
  s.fields.push_back(make_field("rib_right_12", a, Encoding::int16));
  s.fields.back().tissue_class = 3;
  s.fields.push_back(make_field("kidney", b, Encoding::f32, Rounding::nearest));
  s.fields.back().role = FieldRole::traversed;
  s.fields.push_back(safety_field("psi", {&a, &b}, {5.0, 2.0}, Encoding::int16));
  return s;
}

std::filesystem::path temp_dir() {
  const auto d = std::filesystem::temp_directory_path() / ("pcnl_sdf_file_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

void expect_same(const Sdf& a, const Sdf& b) {
  EXPECT_EQ(a.grid.dims, b.grid.dims);
  EXPECT_EQ(a.grid.axes, b.grid.axes);
  EXPECT_EQ(a.grid.origin, b.grid.origin);
  EXPECT_EQ(a.input_hash, b.input_hash);
  EXPECT_EQ(a.clamp_mm, b.clamp_mm);
  EXPECT_EQ(a.algorithm, b.algorithm);
  ASSERT_EQ(a.fields.size(), b.fields.size());
  for (std::size_t i = 0; i < a.fields.size(); ++i) {
    const SdfField &x = a.fields[i], &y = b.fields[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.tissue_class, y.tissue_class);
    EXPECT_EQ(x.role, y.role);
    EXPECT_EQ(x.encoding, y.encoding);
    EXPECT_EQ(x.rounding, y.rounding);
    EXPECT_EQ(x.lsb, y.lsb);
    EXPECT_EQ(x.margin_mm, y.margin_mm);
    EXPECT_EQ(x.f32, y.f32);
    EXPECT_EQ(x.i16, y.i16);
  }
}

TEST(SdfFile, GivenAnAnatomyWhenSavedAndLoadedThenBitIdenticalAndNoTemporaryLeft) {
  const Sdf s = example();
  const Bytes bytes = serialize_sdf(s);
  EXPECT_EQ(bytes.size(), 160 + 64 * 3 + s.grid.voxels() * (2 + 4 + 2) + 4);
  const Sdf back = parse_sdf(bytes.data(), bytes.size(), "mem.sdf");
  expect_same(s, back);
  EXPECT_EQ(serialize_sdf(back), bytes);

  const auto dir = temp_dir();
  const std::string path = (dir / "anatomy.sdf").string();
  save_sdf(s, path);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  std::ifstream in(path, std::ios::binary);
  const Bytes on_disk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(on_disk, bytes);
  expect_same(load_sdf(path), s);
  save_sdf(back, path);  // over an existing file: replaced whole
  EXPECT_EQ(serialize_sdf(load_sdf(path)), bytes);
  std::filesystem::remove_all(dir);
}

// ------------------------------------------------------------------------ mutations

constexpr std::size_t kHeader = 160 + 64 * 3;  // of example()
std::size_t desc(std::size_t field, std::size_t at) { return 156 + 64 * field + at; }

template <class T>
void set(Bytes& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof(T));
}
template <class T>
T read(const Bytes& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

/// Recomputes the header CRC (a mutation that should reach the checks behind it).
void reseal_header(Bytes& b) { set<std::uint32_t>(b, kHeader - 4, field::crc32(b.data(), kHeader - 4)); }
/// Recomputes every CRC from the descriptors' offsets (payloads intact in place).
void reseal_all(Bytes& b, std::size_t nodes) {
  const std::size_t sizes[3] = {2 * nodes, 4 * nodes, 2 * nodes};
  for (std::size_t f = 0; f < 3; ++f) {
    const auto off = read<std::uint64_t>(b, desc(f, 48));
    set<std::uint32_t>(b, desc(f, 56), field::crc32(b.data() + off, sizes[f]));
  }
  reseal_header(b);
  set<std::uint32_t>(b, b.size() - 4, field::crc32(b.data() + kHeader, b.size() - 4 - kHeader));
}

struct Mutation {
  const char* name;
  std::function<void(Bytes&, std::size_t nodes)> mutate;
  const char* expect;  ///< a part of the message
};

const Mutation kMutations[] = {
    {"BadMagic", [](Bytes& b, std::size_t) { b[3] = 'X'; }, "bad magic"},
    {"OtherVersionLetter", [](Bytes& b, std::size_t) { b[7] = '2'; }, "version: expected 1"},
    {"OtherVersionNumber", [](Bytes& b, std::size_t) { set<std::uint32_t>(b, 8, 2); }, "version: expected 1, found 2"},
    {"TruncatedInTheHeader", [](Bytes& b, std::size_t) { b.resize(100); }, "truncated: 100 bytes"},
    {"TruncatedInThePayload", [](Bytes& b, std::size_t) { b.pop_back(); }, "truncated"},
    {"ExcessBytes", [](Bytes& b, std::size_t) { b.push_back(0); }, "excess bytes"},
    {"HeaderCrc", [](Bytes& b, std::size_t) { b[20] ^= 1; }, "header CRC mismatch"},
    {"PayloadCrc", [](Bytes& b, std::size_t) { b[kHeader + 3] ^= 1; }, "field 0 (rib_right_12): payload CRC mismatch"},
    {"TrailerCrc", [](Bytes& b, std::size_t) { b.back() ^= 1; }, "trailer CRC mismatch"},
    {"HeaderBytes", [](Bytes& b, std::size_t) { set<std::uint32_t>(b, 12, 160); }, "header bytes: expected 352"},
    {"FieldCountZero", [](Bytes& b, std::size_t) { set<std::uint32_t>(b, 124, 0); }, "field count: expected 1 to 32, found 0"},
    {"DimTooSmall",
     [](Bytes& b, std::size_t) {
       set<std::int32_t>(b, 116, 1);
       reseal_header(b);
     },
     "dims[1]: expected 2 to 1024 nodes, found 1"},
    {"DimTooLarge",
     [](Bytes& b, std::size_t) {
       set<std::int32_t>(b, 120, 2000);
       reseal_header(b);
     },
     "dims[2]: expected 2 to 1024 nodes, found 2000"},
    {"ZeroAxis",
     [](Bytes& b, std::size_t) {
       for (std::size_t r = 0; r < 3; ++r) set<double>(b, 16 + 8 * (6 + r), 0.0);
       reseal_header(b);
     },
     "axis 2 is zero"},
    {"NonOrthogonalAxes",
     [](Bytes& b, std::size_t) {
       set<double>(b, 16, read<double>(b, 16) + 0.01);
       reseal_header(b);
     },
     "axes not orthogonal"},
    {"NonFiniteAxis",
     [](Bytes& b, std::size_t) {
       set<double>(b, 16 + 8 * 4, std::numeric_limits<double>::quiet_NaN());
       reseal_header(b);
     },
     "A[1][1]: expected a finite number"},
    {"NonFiniteOrigin",
     [](Bytes& b, std::size_t) {
       set<double>(b, 88, std::numeric_limits<double>::infinity());
       reseal_header(b);
     },
     "origin[0]: expected a finite number, found inf"},
    {"HalfDiagonalDisagrees",
     [](Bytes& b, std::size_t) {
       set<double>(b, 144, read<double>(b, 144) * 1.01);
       reseal_header(b);
     },
     "half diagonal: the header says"},
    {"NonFiniteClamp",
     [](Bytes& b, std::size_t) {
       set<double>(b, 136, std::numeric_limits<double>::quiet_NaN());
       reseal_header(b);
     },
     "clamp_mm: expected a finite number"},
    {"UnknownAlgorithm",
     [](Bytes& b, std::size_t) {
       set<std::uint32_t>(b, 152, 7);
       reseal_header(b);
     },
     "EDT algorithm: expected 1 or 2, found 7"},
    {"UnknownRole",
     [](Bytes& b, std::size_t) {
       b[desc(1, 33)] = 9;
       reseal_header(b);
     },
     "field 1 (kidney): role: expected 0 to 4, found 9"},
    {"UnknownEncoding",
     [](Bytes& b, std::size_t) {
       b[desc(0, 34)] = 2;
       reseal_header(b);
     },
     "field 0 (rib_right_12): encoding"},
    {"SafetyFieldNotFloorRounded",
     [](Bytes& b, std::size_t) {
       b[desc(2, 35)] = 0;
       reseal_header(b);
     },
     "field 2 (psi): rounding: a safety field must be floor-rounded"},
    {"NonFiniteMargin",
     [](Bytes& b, std::size_t) {
       set<double>(b, desc(2, 40), std::numeric_limits<double>::infinity());
       reseal_header(b);
     },
     "field 2 (psi): margin: expected a finite number"},
    {"BadLsb",
     [](Bytes& b, std::size_t) {
       set<float>(b, desc(0, 36), -1.0f);
       reseal_header(b);
     },
     "field 0 (rib_right_12): LSB"},
    {"NameWithoutNul",
     [](Bytes& b, std::size_t) {
       std::memset(b.data() + desc(0, 0), 'a', 32);
       reseal_header(b);
     },
     "field 0: name"},
    {"RepeatedName",
     [](Bytes& b, std::size_t) {
       std::memcpy(b.data() + desc(2, 0), "kidney\0", 7);
       reseal_header(b);
     },
     "field 2: name 'kidney' repeated"},
    {"OverlappingPayloads",
     [](Bytes& b, std::size_t) {
       set<std::uint64_t>(b, desc(1, 48), read<std::uint64_t>(b, desc(1, 48)) - 2);
       reseal_header(b);
     },
     "overlaps the payload before it"},
    {"PayloadOutsideTheFile",
     [](Bytes& b, std::size_t) {
       set<std::uint64_t>(b, desc(2, 48), b.size() - 6);
       reseal_header(b);
     },
     "field 2 (psi): payload at"},
    {"PayloadInTheHeader",
     [](Bytes& b, std::size_t) {
       set<std::uint64_t>(b, desc(0, 48), 8);
       reseal_header(b);
     },
     "outside the payload area"},
    {"NonFiniteValue",
     [](Bytes& b, std::size_t nodes) {
       set<float>(b, read<std::uint64_t>(b, desc(1, 48)) + 4 * 17, std::numeric_limits<float>::quiet_NaN());
       reseal_all(b, nodes);
     },
     "field 1 (kidney): node 17: non-finite value"},
};

class SdfFileRefusal : public ::testing::TestWithParam<Mutation> {};

TEST_P(SdfFileRefusal, GivenAMutatedFileWhenParsedThenRefusedNamingTheFileAndTheFault) {
  const Sdf good = example();
  Bytes b = serialize_sdf(good);
  GetParam().mutate(b, good.grid.voxels());
  try {
    parse_sdf(b.data(), b.size(), "ct/anatomy.sdf");
    FAIL() << "accepted";
  } catch (const SdfError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("ct/anatomy.sdf: ", 0), 0u) << m;
    EXPECT_NE(m.find(GetParam().expect), std::string::npos) << m;
  }
}

INSTANTIATE_TEST_SUITE_P(EveryFault, SdfFileRefusal, ::testing::ValuesIn(kMutations),
                         [](const ::testing::TestParamInfo<Mutation>& i) { return std::string(i.param.name); });

TEST(SdfFile, GivenARefusedFileWhenLoadedOverAnAnatomyThenTheAnatomyIsUntouched) {
  const auto dir = temp_dir();
  const std::string path = (dir / "bad.sdf").string();
  Bytes b = serialize_sdf(example());
  b[kHeader + 3] ^= 1;
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  Sdf mine = example();
  mine.fields.resize(1);
  const Sdf before = mine;
  try {
    mine = load_sdf(path);
    FAIL() << "accepted";
  } catch (const SdfError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": field 0 (rib_right_12): payload CRC"), std::string::npos) << e.what();
  }
  expect_same(mine, before);
  try {
    mine = load_sdf((dir / "missing.sdf").string());
    FAIL() << "accepted";
  } catch (const SdfError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.sdf: cannot open"), std::string::npos) << e.what();
  }
  expect_same(mine, before);
  std::filesystem::remove_all(dir);
}

TEST(SdfFile, GivenAnAnatomyThatCannotBeWrittenWhenSerialisedThenRefused) {
  Sdf s = example();
  s.fields[1].f32.pop_back();
  EXPECT_THROW(serialize_sdf(s), SdfError);
  s.fields.clear();
  EXPECT_THROW(serialize_sdf(s), SdfError);
  EXPECT_THROW(make_field(std::string(32, 'x'), {1.0}, Encoding::f32), SdfError);
  EXPECT_THROW(make_field("nan", {std::nan("")}, Encoding::int16), SdfError);
}

// ------------------------------------------------------------------------ storage (§4.3)

TEST(SdfStorage, GivenValuesWhenStoredFloorRoundedThenNeverAboveTheTruthAndWithinOneStep) {
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> u(-63.0, 63.0);
  std::vector<double> phi(20000);
  for (auto& v : phi) v = u(rng);
  phi[0] = 1.0 / 3.0, phi[1] = -1.0 / 3.0, phi[2] = 0.0, phi[3] = 5.0 * kInt16Lsb;
  const SdfField i16 = make_field("a", phi, Encoding::int16), f32 = make_field("b", phi, Encoding::f32);
  const SdfField near = make_field("c", phi, Encoding::int16, Rounding::nearest);
  for (std::size_t i = 0; i < phi.size(); ++i) {
    ASSERT_LE(i16.value(i), phi[i]);
    ASSERT_GT(i16.value(i), phi[i] - kInt16Lsb);
    ASSERT_LE(f32.value(i), phi[i]);
    ASSERT_GT(f32.value(i), phi[i] - 1e-5);
    ASSERT_LE(std::fabs(near.value(i) - phi[i]), 0.5 * kInt16Lsb);
  }
  EXPECT_EQ(i16.value(3), phi[3]);  // exact multiples stay exact
  // Saturation: beyond ±64 mm the int16 range ends.
  const SdfField sat = make_field("s", {100.0, -100.0}, Encoding::int16);
  EXPECT_EQ(sat.i16[0], 32767);
  EXPECT_EQ(sat.i16[1], -32768);
}

TEST(SdfStorage, GivenClassFieldsAndMarginsWhenTheSafetyFieldIsBuiltThenItIsTheFloorOfTheMinimumLessTheMargin) {
  const std::vector<double> rib{3.0, 10.0, -1.0, 7.25}, colon{12.0, 4.0, 9.0, 7.25};
  const SdfField psi = safety_field("psi", {&rib, &colon}, {5.0, 2.0}, Encoding::int16);
  EXPECT_EQ(psi.role, FieldRole::safety);
  EXPECT_EQ(psi.rounding, Rounding::floor);
  EXPECT_EQ(psi.margin_mm, 5.0);
  const double want[] = {-2.0, 2.0, -6.0, 2.25};
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(psi.value(i), want[i]) << i;
  EXPECT_THROW(safety_field("psi", {&rib, &colon}, {5.0}, Encoding::int16), SdfError);
  const std::vector<double> shorter{1.0};
  EXPECT_THROW(safety_field("psi", {&rib, &shorter}, {5.0, 2.0}, Encoding::int16), SdfError);
}

}  // namespace
}  // namespace pcnl::anatomy
