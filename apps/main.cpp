// ferroclimb: one subcommand per use. Glue only; the work is done by the parts.

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb::apps {

std::string dataDir() {
  if (const char* env = std::getenv("FERROCLIMB_DATA_DIR")) return env;
  namespace fs = std::filesystem;
  if (fs::exists(fs::path(FERROCLIMB_SOURCE_DATA_DIR) / "config"))
    return FERROCLIMB_SOURCE_DATA_DIR;
  return FERROCLIMB_INSTALL_DATA_DIR;
}

std::string defaultRobotConfig() { return dataDir() + "/config/magnecko.yaml"; }

std::string resolveScene(const std::string& scene) {
  namespace fs = std::filesystem;
  if (fs::exists(scene)) return scene;
  const fs::path stored = fs::path(dataDir()) / "datasets" / "scenes" / (scene + ".yaml");
  if (scene.find('/') == std::string::npos && fs::exists(stored)) return stored.string();
  throw InputError(scene + ": no such scene file, and no stored scene of that name");
}

}  // namespace ferroclimb::apps

int main(int argc, char** argv) {
  CLI::App app{
      "ferroclimb: perception, foothold planning and control for magnetic climbing quadrupeds"};
  app.require_subcommand(1);
  ferroclimb::apps::addDatasetCommand(app);
  ferroclimb::apps::addPerceiveCommand(app);
  ferroclimb::apps::addRunCommand(app);
  ferroclimb::apps::addMapCommand(app);
  ferroclimb::apps::addPlanCommand(app);
  ferroclimb::apps::addSimCommand(app);
  ferroclimb::apps::addClimbCommand(app);
  ferroclimb::apps::addBenchCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const ferroclimb::InputError& e) {
    std::cerr << "ferroclimb: " << e.what() << "\n";
    return 2;
  } catch (const ferroclimb::RunError& e) {
    std::cerr << "ferroclimb: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "ferroclimb: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
