// prepareJob refuses what it must before anything is opened or built.
#include "leaf_probe/probing/job_setup.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;

// A folder that holds a job is refused without --resume, before the study opens: the operator reads why, not a
// study error about a missing job id (as a second `probe_job --out SAME --study S` did).
TEST(JobSetup, AFolderHoldingAJobIsRefusedBeforeTheStudyOpens) {
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_job_setup_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "probe_attempts.csv") << "plant,segment\n";
  JobSetupOptions options;
  options.out = dir.string();
  options.study = (dir / "study.sqlite").string();
  const auto setup = prepareJob(options);
  ASSERT_FALSE(setup);
  EXPECT_NE(setup.error().find("holds a job"), std::string::npos) << setup.error();
  EXPECT_EQ(setup.code(), ErrorCode::kInvalidInput);
  EXPECT_FALSE(fs::exists(dir / "study.sqlite")) << "the study was opened";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace leaf_probe
