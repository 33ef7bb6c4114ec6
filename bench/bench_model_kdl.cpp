// bench_model_kdl: the console arm model (src/model) against orocos-KDL in the same run, on the
// same chain and the same joint configurations.
//
// Both sides load models/console_arm.urdf: ours through model::Chain::from_urdf_file with the
// console's options, KDL's through the model test oracle's builder (tests/support/
// kdl_console_chain.hpp) plus one fixed segment that carries the tool point, so that KDL's chain
// end is our tool frame T. Quantities, per call:
//   gravity   model::gravity                   vs ChainDynParam::JntToGravity (KDL's gravity API)
//                                                 and ChainIdSolver_RNE::CartToJnt (q̇ = q̈ = 0)
//   fk        model::tool_pose                 vs ChainFkSolverPos_recursive::JntToCart
//   jacobian  model::tool_jacobian             vs ChainJntToJacSolver::JntToJac
// Before timing, every configuration is computed by both and compared (torques N·m, positions m,
// rotation entries, Jacobian entries): a difference above 1e-9 aborts with a message, so the
// ratios compare equal work. After the runs a table prints CPU ns per call and KDL/ours per
// quantity (the median over --benchmark_repetitions).

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "model/chain.hpp"
#include "model/model_test_util.hpp"
#include "support/kdl_console_chain.hpp"

namespace {

using namespace openmaster;
using model::VectorX;

constexpr int kConfigurations = 1024;  // cycled through by every benchmark
constexpr uint64_t kSeed = 20260422;   // the same configurations for both sides
constexpr double kAgreementTol = 1e-9;

KDL::Frame to_kdl(const core::Pose& X) {
  const core::Mat3& R = X.linear();
  const core::Vec3& p = X.translation();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(p.x(), p.y(), p.z()));
}

// The console arm both ways, the configurations, and every solver (preallocated).
struct Models {
  model::Chain chain = model::Chain::from_urdf_file(model::test::console_arm_path(),
                                                    model::test::console_arm_options());
  model::Workspace ws{chain};
  VectorX tau = VectorX::Zero(chain.dof());
  model::Jacobian J = model::Jacobian::Zero(6, chain.dof());
  KDL::Chain kchain = build_kdl_chain(chain);
  KDL::Vector g{chain.gravity_B().x(), chain.gravity_B().y(), chain.gravity_B().z()};
  KDL::ChainDynParam dyn{kchain, g};
  KDL::ChainIdSolver_RNE rne{kchain, g};
  KDL::ChainFkSolverPos_recursive fk{kchain};
  KDL::ChainJntToJacSolver jac{kchain};
  KDL::JntArray ktau{kchain.getNrOfJoints()}, zero{kchain.getNrOfJoints()};
  KDL::Wrenches f_ext{kchain.getNrOfSegments(), KDL::Wrench::Zero()};
  KDL::Frame F;
  KDL::Jacobian kJ{kchain.getNrOfJoints()};
  std::vector<VectorX> q;
  std::vector<KDL::JntArray> kq;

  Models() {
    std::mt19937_64 rng(kSeed);
    for (int s = 0; s < kConfigurations; ++s) {
      q.push_back(model::test::random_q(chain, rng));
      KDL::JntArray a(kchain.getNrOfJoints());
      for (int i = 0; i < chain.dof(); ++i) a(static_cast<unsigned>(i)) = q.back()[i];
      kq.push_back(a);
    }
  }

  // The oracle's chain (base_link … link_gear_1) and a fixed segment to the tool point: the
  // oracle's segment 10 ends at link_2dof, the tool link; segment 11 (link_gear_1, locked) is
  // fixed to it.
  static KDL::Chain build_kdl_chain(const model::Chain& chain) {
    const auto urdf = urdf::parseURDF(test::read_text(model::test::console_arm_path()));
    if (!urdf) fail("cannot parse " + model::test::console_arm_path());
    std::vector<std::string> links;
    KDL::Chain k = test::kdl_console_chain(*urdf, links);
    if (static_cast<int>(k.getNrOfJoints()) != chain.dof() || links.size() != 11 ||
        links[9] != chain.tip_link()) {
      fail("the KDL chain does not end at the model's tip link '" + chain.tip_link() + "'");
    }
    const KDL::Frame X_tip_gear = k.getSegment(10).pose(0.0);
    k.addSegment(KDL::Segment("tool", KDL::Joint(KDL::Joint::Fixed),
                              X_tip_gear.Inverse() * to_kdl(chain.X_tip_tool())));
    return k;
  }

  [[noreturn]] static void fail(const std::string& what) {
    std::fprintf(stderr, "bench_model_kdl: %s\n", what.c_str());
    std::exit(1);
  }

  // Every configuration through both sides; aborts when they disagree beyond kAgreementTol.
  void verify() {
    double d_tau = 0.0, d_rne = 0.0, d_pose = 0.0, d_jac = 0.0, max_tau = 0.0;
    for (std::size_t s = 0; s < q.size(); ++s) {
      model::gravity(chain, ws, q[s], tau);
      if (dyn.JntToGravity(kq[s], ktau) < 0) fail("ChainDynParam::JntToGravity failed");
      KDL::JntArray rne_tau(kchain.getNrOfJoints());
      if (rne.CartToJnt(kq[s], zero, zero, f_ext, rne_tau) < 0) fail("ChainIdSolver_RNE failed");
      for (int i = 0; i < chain.dof(); ++i) {
        const auto u = static_cast<unsigned>(i);
        d_tau = std::max(d_tau, std::abs(tau[i] - ktau(u)));
        d_rne = std::max(d_rne, std::abs(tau[i] - rne_tau(u)));
        max_tau = std::max(max_tau, std::abs(tau[i]));
      }
      const core::Pose& X = model::tool_pose(chain, ws, q[s]);
      if (fk.JntToCart(kq[s], F) < 0) fail("ChainFkSolverPos_recursive::JntToCart failed");
      for (int r = 0; r < 3; ++r) {
        d_pose = std::max(d_pose, std::abs(X.translation()[r] - F.p(r)));
        for (int c = 0; c < 3; ++c)
          d_pose = std::max(d_pose, std::abs(X.linear()(r, c) - F.M(r, c)));
      }
      model::tool_jacobian(chain, ws, q[s], J);
      if (jac.JntToJac(kq[s], kJ) < 0) fail("ChainJntToJacSolver::JntToJac failed");
      for (int r = 0; r < 6; ++r) {
        for (int c = 0; c < chain.dof(); ++c) d_jac = std::max(d_jac, std::abs(J(r, c) - kJ(r, c)));
      }
    }
    std::printf(
        "bench_model_kdl: %d configurations (seed %llu) agree: max |dtau| %.2e N·m (JntToGravity), "
        "%.2e (RNE), |tau| up to %.2f N·m; max |dX| %.2e; max |dJ| %.2e\n",
        kConfigurations, static_cast<unsigned long long>(kSeed), d_tau, d_rne, max_tau, d_pose,
        d_jac);
    if (!(max_tau > 1.0)) fail("the torques are near zero: the comparison would be vacuous");
    if (!(std::max({d_tau, d_rne, d_pose, d_jac}) <= kAgreementTol)) {
      fail("OpenMaster and KDL disagree beyond 1e-9: the ratios would not compare equal work");
    }
  }
};

// Keeps every run's CPU time per call (ns), by name, for the ratio table (CPU time: on a shared
// machine the wall time also counts the time other processes held the core).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  using benchmark::ConsoleReporter::ConsoleReporter;
  void ReportRuns(const std::vector<Run>& reports) override {
    for (const Run& r : reports) {
      if (r.run_type == Run::RT_Iteration && !r.error_occurred &&
          r.time_unit == benchmark::kNanosecond) {
        ns_[r.run_name.function_name].push_back(r.GetAdjustedCPUTime());
      }
    }
    ConsoleReporter::ReportRuns(reports);
  }
  // Median over repetitions; NaN when the benchmark did not run (filtered out).
  [[nodiscard]] double ns(const std::string& name) const {
    const auto it = ns_.find(name);
    if (it == ns_.end()) return std::nan("");
    std::vector<double> v = it->second;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }

 private:
  std::map<std::string, std::vector<double>> ns_;
};

template <class F>
void add(const std::string& name, F&& call) {
  benchmark::RegisterBenchmark(name.c_str(), [call](benchmark::State& state) mutable {
    std::size_t s = 0;
    for (auto _ : state) {
      call(s);
      s = (s + 1) % kConfigurations;
    }
  })->Unit(benchmark::kNanosecond);
}

void print_ratios(const RatioReporter& rep) {
  struct Row {
    const char* quantity;
    const char* ours;
    const char* kdl;
  };
  const Row rows[] = {{"gravity", "gravity/openmaster", "gravity/kdl_JntToGravity"},
                      {"gravity", "gravity/openmaster", "gravity/kdl_ChainIdSolver_RNE"},
                      {"fk", "fk/openmaster", "fk/kdl_JntToCart"},
                      {"jacobian", "jacobian/openmaster", "jacobian/kdl_JntToJac"}};
  std::printf("\n%-9s %-30s %12s %12s %10s\n", "quantity", "KDL call", "ours CPU ns", "KDL CPU ns",
              "KDL/ours");
  for (const Row& r : rows) {
    const double ours = rep.ns(r.ours), kdl = rep.ns(r.kdl);
    if (std::isnan(ours) || std::isnan(kdl)) continue;
    const std::string call = std::string(r.kdl).substr(std::string(r.kdl).find('/') + 1);
    std::printf("%-9s %-30s %12.1f %12.1f %9.2fx\n", r.quantity, call.c_str(), ours, kdl,
                kdl / ours);
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Models m;
  m.verify();
  add("gravity/openmaster", [&m](std::size_t s) {
    model::gravity(m.chain, m.ws, m.q[s], m.tau);
    benchmark::DoNotOptimize(m.tau.data());
  });
  add("gravity/kdl_JntToGravity", [&m](std::size_t s) {
    m.dyn.JntToGravity(m.kq[s], m.ktau);
    benchmark::DoNotOptimize(m.ktau.data.data());
  });
  add("gravity/kdl_ChainIdSolver_RNE", [&m](std::size_t s) {
    m.rne.CartToJnt(m.kq[s], m.zero, m.zero, m.f_ext, m.ktau);
    benchmark::DoNotOptimize(m.ktau.data.data());
  });
  add("fk/openmaster",
      [&m](std::size_t s) { benchmark::DoNotOptimize(&model::tool_pose(m.chain, m.ws, m.q[s])); });
  add("fk/kdl_JntToCart", [&m](std::size_t s) {
    m.fk.JntToCart(m.kq[s], m.F);
    benchmark::DoNotOptimize(&m.F);
  });
  add("jacobian/openmaster", [&m](std::size_t s) {
    model::tool_jacobian(m.chain, m.ws, m.q[s], m.J);
    benchmark::DoNotOptimize(m.J.data());
  });
  add("jacobian/kdl_JntToJac", [&m](std::size_t s) {
    m.jac.JntToJac(m.kq[s], m.kJ);
    benchmark::DoNotOptimize(m.kJ.data.data());
  });
  RatioReporter reporter(isatty(STDOUT_FILENO) != 0 ? benchmark::ConsoleReporter::OO_ColorTabular
                                                    : benchmark::ConsoleReporter::OO_Tabular);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  print_ratios(reporter);
  return 0;
}
