#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>

#include "vrprop.h"

TEST(Version, ApiVersionMatchesHeader) { EXPECT_EQ(vrp_api_version(), VRP_API_VERSION); }

TEST(Version, VersionStringMatchesTopLevelVersionFile) {
  std::ifstream file(VRP_TEST_VERSION_FILE);
  std::string expected;
  ASSERT_TRUE(std::getline(file, expected)) << "cannot read " << VRP_TEST_VERSION_FILE;
  EXPECT_EQ(std::string(vrp_version_string()), expected);
}

TEST(Version, BuildInfoNamesLinkedDependencies) {
  const std::string info = vrp_build_info();
  EXPECT_NE(info.find(std::string("vrprop ") + vrp_version_string()), std::string::npos) << info;
  EXPECT_NE(info.find("onnxruntime 1."), std::string::npos) << info;
  EXPECT_NE(info.find("zenoh 1.10.2"), std::string::npos) << info;
}

TEST(Version, SameMajorOlderMinorIsAccepted) {
  EXPECT_EQ(vrp_check_api_version(VRP_MAKE_VERSION(0, 0, 7)), VRP_OK);
  EXPECT_STREQ(vrp_last_error(), "");
}

TEST(Version, OtherMajorIsRejectedWithAMessage) {
  EXPECT_EQ(vrp_check_api_version(VRP_MAKE_VERSION(1, 0, 0)), VRP_ERROR_VERSION_MISMATCH);
  EXPECT_NE(std::strstr(vrp_last_error(), "built for vrprop API 1.0.0"), nullptr) << vrp_last_error();
}

TEST(Version, NewerMinorIsRejected) {
  const uint32_t newer = VRP_MAKE_VERSION(VRP_VERSION_MAJOR(VRP_API_VERSION), VRP_VERSION_MINOR(VRP_API_VERSION) + 1, 0);
  EXPECT_EQ(vrp_check_api_version(newer), VRP_ERROR_VERSION_MISMATCH);
}

TEST(Status, EveryStatusHasAName) {
  EXPECT_STREQ(vrp_status_string(VRP_OK), "VRP_OK");
  EXPECT_STREQ(vrp_status_string(VRP_ERROR_DECODE), "VRP_ERROR_DECODE");
  EXPECT_STREQ(vrp_status_string(12345), "VRP_ERROR_UNKNOWN");
}
