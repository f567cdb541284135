// Shared helpers of the NIfTI tests: a fresh temporary folder per test, a small valid raw file
// to mutate, and the refusal check ("FILE: FIELD: expected …, found …").
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "test/imaging/nifti_raw.hpp"
#include "tools/imaging/nifti.hpp"

namespace pcnl::imaging::testing {

class NiftiDir : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("nifti-" + std::to_string(::getpid()) + "-" + info->test_suite_name() + "-" + info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  /// A valid 4 × 3 × 2 UINT16 volume, sform only (codes 0 / 1), values 0 … 23.
  static RawNifti small_raw(int version = 1) {
    RawNifti r;
    r.version = version;
    r.dim = {3, 4, 3, 2, 1, 1, 1, 1};
    std::vector<std::uint16_t> v(24);
    for (std::size_t n = 0; n < v.size(); ++n) v[n] = static_cast<std::uint16_t>(n);
    r.set_values(v);
    r.srow = {{{0.8, 0, 0, -10}, {0, 0.8, 0, 20}, {0, 0, 2.5, 30}}};
    return r;
  }

  /// Writes `raw` as `name` and expects read_nifti to refuse it naming `field`.
  void expect_refused(const RawNifti& raw, const std::string& name, const std::string& field,
                      NiftiXform xform = NiftiXform::automatic) {
    raw.write(path(name));
    expect_refused_file(path(name), field, xform);
  }

  static void expect_refused_file(const std::string& file, const std::string& field,
                                  NiftiXform xform = NiftiXform::automatic) {
    try {
      (void)read_nifti(file, xform);
      ADD_FAILURE() << file << " was accepted; expected a refusal naming " << field;
    } catch (const NiftiError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(file + ": ", 0), 0u) << what;
      EXPECT_NE(e.field().find(field), std::string::npos) << "field " << e.field() << " in: " << what;
      EXPECT_NE(what.find("expected"), std::string::npos) << what;
      EXPECT_NE(what.find("found"), std::string::npos) << what;
    }
  }

 private:
  std::filesystem::path dir_;
};

}  // namespace pcnl::imaging::testing
