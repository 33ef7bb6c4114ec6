// `openmaster model info|fk|gravity`: load a console-arm URDF the way the controllers do and
// print the chain, the tool pose X_WT and the gravity torques, to check a file before
// connecting hardware.

#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "model/chain.hpp"
#include "model/model_config.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_model {
namespace {

using openmaster::model::Chain;
using openmaster::model::JointType;
using openmaster::model::Pose;
using openmaster::model::Vec3;
using openmaster::model::VectorX;

enum class What { kInfo, kFk, kGravity };

struct Options {
  std::string urdf;
  std::string q;
  std::string tip;
  std::string lock = "gear_1_joint,gear_2_joint";
  std::string tool;
  double mass_scale = 1.0;
  bool json = false;
};

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    if (b != std::string::npos) out.push_back(item.substr(b, e - b + 1));
  }
  return out;
}

std::vector<double> parse_numbers(const std::string& text, const char* option) {
  std::vector<double> out;
  for (const auto& item : split(text)) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    if (used != item.size() || !std::isfinite(v)) {
      throw std::runtime_error(fmt::format("{}: '{}' is not a number", option, item));
    }
    out.push_back(v);
  }
  return out;
}

std::string default_urdf() {
  const std::filesystem::path in_source =
      std::filesystem::path(OPENMASTER_SOURCE_DIR) / "models" / "console_arm.urdf";
  if (std::filesystem::exists(in_source)) return in_source.string();
  return "models/console_arm.urdf";
}

// URDF convention: R = Rz(yaw)·Ry(pitch)·Rx(roll).
Vec3 rpy_of(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  return fmt::format("{:.17g}", v);
}

std::string json_vector(const Vec3& v) {
  return fmt::format("[{}, {}, {}]", json_number(v.x()), json_number(v.y()), json_number(v.z()));
}

const char* type_name(JointType t) { return t == JointType::kRevolute ? "revolute" : "prismatic"; }

int run(What what, const Options& o) {
  openmaster::model::ArmModelConfig config;
  config.urdf = o.urdf.empty() ? default_urdf() : o.urdf;
  config.tip_link = o.tip;
  config.locked_joints = o.lock == "none" ? std::vector<std::string>{} : split(o.lock);
  config.mass_scale = o.mass_scale;
  if (o.mass_scale == 1.0) config.scaled_links.clear();
  if (!o.tool.empty()) {
    const auto t = parse_numbers(o.tool, "--tool");
    if (t.size() != 3) {
      throw std::runtime_error(
          fmt::format("--tool: expected 3 values (x,y,z in m), got {}", t.size()));
    }
    config.tool_xyz_m = {t[0], t[1], t[2]};
  }
  const Chain chain = Chain::from_urdf_file(config.urdf, config.chain_options());
  const int n = chain.dof();

  VectorX q = VectorX::Zero(n);
  if (!o.q.empty()) {
    const auto values = parse_numbers(o.q, "--q");
    if (static_cast<int>(values.size()) != n) {
      throw std::runtime_error(
          fmt::format("--q: expected {} joint values (rad or m) for {}, got {}", n, config.urdf,
                      values.size()));
    }
    for (int i = 0; i < n; ++i) q[i] = values[static_cast<std::size_t>(i)];
  }
  std::vector<std::string> outside;
  for (int i = 0; i < n; ++i) {
    const auto& j = chain.joint(i);
    if (q[i] < j.lower || q[i] > j.upper) outside.push_back(j.name);
  }

  openmaster::model::Workspace ws(chain);
  VectorX tau(n);
  openmaster::model::gravity(chain, ws, q, tau);  // also runs forward kinematics
  const Pose& X_WT = ws.X_BT;
  const Eigen::Quaterniond quat(X_WT.linear());
  const Vec3 rpy = rpy_of(X_WT.linear());
  const bool show_chain = what == What::kInfo;
  const bool show_fk = what != What::kGravity;
  const bool show_gravity = what != What::kFk;

  if (o.json) {
    fmt::print("{{\n  \"urdf\": \"{}\",\n  \"tip_link\": \"{}\",\n", config.urdf, chain.tip_link());
    fmt::print("  \"q\": [");
    for (int i = 0; i < n; ++i) fmt::print("{}{}", i ? ", " : "", json_number(q[i]));
    fmt::print("],\n  \"q_outside_limits\": [");
    for (std::size_t i = 0; i < outside.size(); ++i)
      fmt::print("{}\"{}\"", i ? ", " : "", outside[i]);
    fmt::print("]");
    if (show_chain) {
      fmt::print(
          ",\n  \"gravity_B_mps2\": {},\n  \"base_mass_kg\": {},\n  \"moving_mass_kg\": {},\n",
          json_vector(chain.gravity_B()), json_number(chain.base_mass()),
          json_number(chain.moving_mass()));
      fmt::print("  \"tool_in_tip_m\": {},\n  \"joints\": [\n",
                 json_vector(chain.X_tip_tool().translation()));
      for (int i = 0; i < n; ++i) {
        const auto& j = chain.joint(i);
        fmt::print(
            "    {{\"name\": \"{}\", \"type\": \"{}\", \"axis\": {}, \"lower\": {}, \"upper\": {}, "
            "\"velocity_limit\": {}, \"effort_limit\": {}, \"damping\": {}, \"friction\": {}, "
            "\"body_mass_kg\": {}, \"body_com_m\": {}}}{}\n",
            j.name, type_name(j.type), json_vector(j.axis), json_number(j.lower),
            json_number(j.upper), json_number(j.velocity_limit), json_number(j.effort_limit),
            json_number(j.damping), json_number(j.friction), json_number(j.mass),
            json_vector(j.com), i + 1 < n ? "," : "");
      }
      fmt::print("  ]");
    }
    if (show_fk) {
      fmt::print(
          ",\n  \"X_WT\": {{\"position_m\": {}, \"quaternion_xyzw\": [{}, {}, {}, {}], "
          "\"rpy_rad\": {}}}",
          json_vector(X_WT.translation()), json_number(quat.x()), json_number(quat.y()),
          json_number(quat.z()), json_number(quat.w()), json_vector(rpy));
      if (what == What::kFk) {
        fmt::print(",\n  \"joint_origins_W_m\": {{");
        for (int i = 0; i < n; ++i) {
          fmt::print("{}\"{}\": {}", i ? ", " : "", chain.joint(i).name,
                     json_vector(ws.X_BJ[static_cast<std::size_t>(i)].translation()));
        }
        fmt::print("}}");
      }
    }
    if (show_gravity) {
      fmt::print(",\n  \"gravity_torque\": [");
      for (int i = 0; i < n; ++i) fmt::print("{}{}", i ? ", " : "", json_number(tau[i]));
      fmt::print("]");
    }
    fmt::print("\n}}\n");
    return 0;
  }

  fmt::print("{}: {} moving joints, tip {}\n", config.urdf, n, chain.tip_link());
  if (show_chain) {
    fmt::print(
        "gravity in W: ({:.4f}, {:.4f}, {:.4f}) m/s², base mass {:.6f} kg, moving mass {:.6f} kg\n",
        chain.gravity_B().x(), chain.gravity_B().y(), chain.gravity_B().z(), chain.base_mass(),
        chain.moving_mass());
    const Vec3& t = chain.X_tip_tool().translation();
    fmt::print("tool point in {}: ({:.6f}, {:.6f}, {:.6f}) m\n\n", chain.tip_link(), t.x(), t.y(),
               t.z());
    fmt::print("  {:>2}  {:<22} {:<9} {:>9} {:>9} {:>7} {:>7} {:>7} {:>7} {:>10}\n", "#", "joint",
               "type", "lower", "upper", "vel", "effort", "damp", "fric", "body kg");
    for (int i = 0; i < n; ++i) {
      const auto& j = chain.joint(i);
      fmt::print(
          "  {:>2}  {:<22} {:<9} {:>9.4f} {:>9.4f} {:>7.3g} {:>7.3g} {:>7.3g} {:>7.3g} {:>10.6f}\n",
          i + 1, j.name, type_name(j.type), j.lower, j.upper, j.velocity_limit, j.effort_limit,
          j.damping, j.friction, j.mass);
    }
    fmt::print(
        "  (limits rad or m, vel rad/s, effort N·m, damping N·m·s/rad, friction N·m; body = "
        "the link plus everything fixed or locked to it)\n\n");
  }
  fmt::print("q:");
  for (int i = 0; i < n; ++i) fmt::print(" {:.4f}", q[i]);
  fmt::print("\n");
  if (!outside.empty()) {
    fmt::print("note: q is outside the limits of");
    for (const auto& name : outside) fmt::print(" {}", name);
    fmt::print("\n");
  }
  if (show_fk) {
    fmt::print("X_WT position    ({:+.6f}, {:+.6f}, {:+.6f}) m\n", X_WT.translation().x(),
               X_WT.translation().y(), X_WT.translation().z());
    fmt::print("X_WT quaternion  ({:+.6f}, {:+.6f}, {:+.6f}, {:+.6f}) xyzw\n", quat.x(), quat.y(),
               quat.z(), quat.w());
    fmt::print("X_WT rpy         ({:+.6f}, {:+.6f}, {:+.6f}) rad\n", rpy.x(), rpy.y(), rpy.z());
    if (what == What::kFk) {
      fmt::print("joint origins in W (m):\n");
      for (int i = 0; i < n; ++i) {
        const Vec3 p = ws.X_BJ[static_cast<std::size_t>(i)].translation();
        fmt::print("  {:<22} ({:+.6f}, {:+.6f}, {:+.6f})\n", chain.joint(i).name, p.x(), p.y(),
                   p.z());
      }
    }
  }
  if (show_gravity) {
    fmt::print("gravity torque g(q) (N·m or N):\n");
    for (int i = 0; i < n; ++i) fmt::print("  {:<22} {:+.6f}\n", chain.joint(i).name, tau[i]);
  }
  return 0;
}

void add_what(CLI::App& parent, const char* name, const char* help, What what) {
  auto options = std::make_shared<Options>();
  CLI::App* sub = parent.add_subcommand(name, help);
  sub->add_option("--urdf", options->urdf,
                  "URDF file (default: models/console_arm.urdf in the source tree or cwd)");
  sub->add_option("--q", options->q, "joint positions q1,...,qn (rad or m; default all 0)");
  sub->add_option("--tip", options->tip,
                  "link that carries the tool point (default: last moving link)");
  sub->add_option(
      "--lock", options->lock,
      "comma-separated joints held at 0, or 'none' (default: gear_1_joint,gear_2_joint)");
  sub->add_option("--tool", options->tool,
                  "tool point x,y,z in the tip link, m (default: the console-arm handle point)");
  sub->add_option(
      "--mass-scale", options->mass_scale,
      "scale of the wrist-module inertials, 1 (207/203 = 1.0197 for the weighed module)");
  sub->add_flag("--json", options->json, "print JSON");
  sub->callback([what, options] {
    const int code = run(what, *options);
    if (code != 0) throw openmaster::cli::ExitCode{code};
  });
}

const openmaster::cli::Registration kRegistration{
    "model", "Check a console-arm URDF: chain, tool pose X_WT, gravity torques", [](CLI::App& sub) {
      sub.require_subcommand(1);
      add_what(sub, "info", "Print the chain (joints, limits, masses), the tool pose and g(q)",
               What::kInfo);
      add_what(sub, "fk", "Print the tool pose X_WT and the joint origins at q", What::kFk);
      add_what(sub, "gravity", "Print the gravity torques g(q)", What::kGravity);
    }};

}  // namespace
}  // namespace openmaster::cmd_model
