// `minemap feasible ...` end to end on the analytic corridor, bad inputs included.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "feasible/scene.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::feasible {
namespace {

namespace fs = std::filesystem;

struct Files {
  fs::path dir = minemap::test::scratch_dir();
  fs::path map = dir / "corridor.mmap", bt = dir / "corridor.bt", vehicle = dir / "small.yaml";
};

Files files() {
  Files f;
  const occupancy::OccupancyMap map = test::corridor();
  occupancy::save_map(f.map, map);
  occupancy::write_octomap_bt(f.bt, map);
  io::write_vehicle_config(f.vehicle, test::small_vehicle());
  return f;
}

void write(const fs::path& file, const std::string& text) { std::ofstream(file) << text; }

std::string args(const Files& f, const fs::path& map) {
  return " --map " + map.string() + " --vehicle " + f.vehicle.string();
}

TEST(FeasibleCli, GridWritesThePictureJsonAndMapServerFilesForMmapAndBt) {
  const Files f = files();
  for (const fs::path& map : {f.map, f.bt}) {
    const fs::path out = f.dir / ("grid-" + map.extension().string().substr(1));
    const auto r = minemap::test::run_cli("feasible grid" + args(f, map) + " --out " +
                                          out.string() + " --from 1,0,0 --json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    for (const char* name : {"feasible.png", "feasible.json", "feasible.pgm", "feasible.yaml"}) {
      EXPECT_TRUE(fs::exists(out / name)) << name;
    }
    const nlohmann::json j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
    EXPECT_GT(j["vehicle_feasible_cells"].get<int>(), 1000);
    EXPECT_EQ(j["cells_per_heading"].size(), 16u);
    EXPECT_GT(j["reachable_cells"].get<int>(), 1000);
    std::ifstream yaml(out / "feasible.yaml");
    const std::string text((std::istreambuf_iterator<char>(yaml)), {});
    EXPECT_NE(text.find("image: feasible.pgm"), std::string::npos);
    EXPECT_NE(text.find("resolution: 0.05"), std::string::npos);
  }
}

TEST(FeasibleCli, CheckSaysWhyAPoseIsInfeasible) {
  const Files f = files();
  auto r = minemap::test::run_cli("feasible check" + args(f, f.map) + " --pose 5,0,0 --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(nlohmann::json::parse(r.output)["feasible"].get<bool>());
  r = minemap::test::run_cli("feasible check" + args(f, f.map) + " --pose 5,1.5,0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("infeasible: rock"), std::string::npos) << r.output;
}

TEST(FeasibleCli, PlanWritesJsonAndCsvAndFailsWithAReasonWhenThereIsNoPath) {
  const Files f = files();
  const fs::path path = f.dir / "path.json", png = f.dir / "path.png";
  auto r =
      minemap::test::run_cli("feasible plan" + args(f, f.map) + " --from 1,0,0 --to 7,0,0 --out " +
                             path.string() + " --png " + png.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "found");
  EXPECT_GT(j["poses"].size(), 50u);
  EXPECT_TRUE(fs::exists(f.dir / "path.csv"));
  EXPECT_TRUE(fs::exists(png));
  r = minemap::test::run_cli("feasible plan" + args(f, f.map) + " --from 1,0,0 --to 11,0,0 --out " +
                             path.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no path: "), std::string::npos) << r.output;
}

TEST(FeasibleCli, EsdfWritesALoadableFieldAndASlice) {
  const Files f = files();
  const fs::path out = f.dir / "esdf.bin", png = f.dir / "slice.png";
  const auto r =
      minemap::test::run_cli("feasible esdf --map " + f.map.string() + " --out " + out.string() +
                             " --slice 1.0 --png " + png.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(png));
  EXPECT_GT(nlohmann::json::parse(r.output)["blocks"].get<int>(), 100);
}

TEST(FeasibleCli, BadVehicleFilesNameTheFileAndTheKey) {
  const Files f = files();
  const std::string good =
      "length_m: 1\nwidth_m: 0.8\nheight_m: 1.2\nmargin_m: 0.1\nground_clearance_m: "
      "0.1\nmax_slope_deg: 15\nmax_step_m: 0.15\n";
  const struct {
    std::string name, text, expected;
  } cases[] = {
      {"missing.yaml",
       "%YAML:1.0\nwidth_m: 0.8\nheight_m: 1.2\nmargin_m: 0.1\nground_clearance_m: "
       "0.1\nmax_slope_deg: 15\nmax_step_m: 0.15\n",
       "key 'length_m' is missing"},
      {"unknown.yaml", "%YAML:1.0\n" + good + "wheels: 4\n", "unknown key 'wheels'"},
      {"negative.yaml", "%YAML:1.0\n" + good + "min_turning_radius_m: -1\n",
       "min_turning_radius_m"},
      {"zero.json",
       "{\"length_m\": 0, \"width_m\": 0.8, \"height_m\": 1.2, \"margin_m\": 0.1, "
       "\"ground_clearance_m\": 0.1, \"max_slope_deg\": 15, \"max_step_m\": 0.15}",
       "'length_m' is 0"},
      {"text.yaml",
       "%YAML:1.0\n" + good.substr(0, good.find('\n') + 1).replace(0, 11, "length_m: long") +
           good.substr(good.find('\n') + 1),
       "'length_m' is not a number"},
      {"broken.json", "{\"length_m\": ", "cannot parse"},
      {"vehicle.txt", good, "must end in .yaml"},
  };
  for (const auto& c : cases) {
    const fs::path file = f.dir / c.name;
    write(file, c.text);
    const auto r = minemap::test::run_cli("feasible check --map " + f.map.string() + " --vehicle " +
                                          file.string() + " --pose 1,0,0");
    EXPECT_EQ(r.exit_code, 1) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(file.string()), std::string::npos) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.name << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << c.name << ": " << r.output;
  }
}

// --truth: a map of a short simulated roadway, made from the recording's true poses, scored
// against the recording's own world: nothing feasible that the world rejects, most of what
// it accepts found; a folder that is not a simulated recording is refused by name.
TEST(FeasibleCli, GridScoresAgainstTheWorldOfASimulatedRecording) {
  const Files f = files();
  const fs::path rec = f.dir / "roadway", map = f.dir / "roadway.mmap";
  auto r = minemap::test::run_cli("sim roadway --out " + rec.string() +
                                  " --length 12 --junction-spacing 0 --frames 60 --rate 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = minemap::test::run_cli("map integrate --dataset " + rec.string() + " --trajectory " +
                             (rec / "groundtruth.txt").string() + " --out " + map.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path robot = fs::path(MINEMAP_SOURCE_DIR) / "config/vehicles/inspection-robot.yaml";
  r = minemap::test::run_cli("feasible grid --map " + map.string() + " --vehicle " +
                             robot.string() + " --out " + (f.dir / "scored").string() +
                             " --truth " + rec.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_GT(j["map_feasible_poses"].get<int>(), 100);
  EXPECT_EQ(j["false_feasible"].get<int>(), 0) << j["false_feasible_examples"].dump();
  EXPECT_TRUE(j["false_feasible_examples"].empty());
  EXPECT_GT(j["feasible_recall"].get<double>(), 0.5);

  r = minemap::test::run_cli("feasible grid" + args(f, f.map) + " --out " +
                             (f.dir / "g2").string() + " --truth " + f.dir.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("not a minemap sim recording"), std::string::npos) << r.output;
}

TEST(FeasibleCli, BadMapsPosesAndFlags) {
  const Files f = files();
  write(f.dir / "junk.mmap", "not a map");
  const struct {
    std::string arguments, expected;
    int exit_code;
  } cases[] = {
      {"feasible check" + args(f, f.dir / "none.mmap") + " --pose 1,0,0", "none.mmap", 1},
      {"feasible check" + args(f, f.dir / "junk.mmap") + " --pose 1,0,0", "junk.mmap", 1},
      {"feasible check" + args(f, f.map) + " --pose 1,0", "--pose '1,0'", 1},
      {"feasible check" + args(f, f.map) + " --pose 1,nan,0", "--pose '1,nan,0'", 1},
      {"feasible grid" + args(f, f.map) + " --out " + f.dir.string() + "/g --headings 40",
       "heading bins 40", 1},
      {"feasible esdf --map " + f.map.string() + " --out " + f.dir.string() + "/e --max-distance 0",
       "max distance", 1},
      {"feasible grid" + args(f, f.map) + " --out " + (f.map / "sub").string(), "corridor.mmap", 1},
      {"feasible check" + args(f, f.map) + " --pose 1,0,0 --bogus", "bogus", 2},
  };
  for (const auto& c : cases) {
    const auto r = minemap::test::run_cli(c.arguments);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.arguments << ": " << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.arguments << ": " << r.output;
  }
}

}  // namespace
}  // namespace minemap::feasible
