#include "sim/practice_world.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "sim/practice_mjcf.hpp"

namespace openmaster::sim {
namespace {

int require_id(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) {
    throw std::runtime_error("practice scene: the generated model has no '" + name + "'");
  }
  return id;
}

const char* prefix(int arm) { return arm == 0 ? "r_" : "l_"; }

Vec3 vec(const mjtNum* v) { return {v[0], v[1], v[2]}; }

// Is body b the body `root` or below it?
bool under(const mjModel* m, int b, int root) {
  while (b > 0) {
    if (b == root) return true;
    b = m->body_parentid[b];
  }
  return false;
}

}  // namespace

void PracticeWorld::resolve(mjModel* m, const std::array<int, kArms>& instrument_bodies) {
  for (int a = 0; a < kArms; ++a) {
    auto& id = ids_[static_cast<std::size_t>(a)];
    const std::string p = prefix(a);
    const auto q = [&](const char* j) { return m->jnt_qposadr[require_id(m, mjOBJ_JOINT, p + j)]; };
    id.wrist_pitch_q = q("wrist_pitch");
    id.wrist_yaw_q = q("wrist_yaw");
    id.jaw_a_q = q("jaw_a");
    id.jaw_b_q = q("jaw_b");
    id.act_pitch = require_id(m, mjOBJ_ACTUATOR, p + "wrist_pitch");
    id.act_yaw = require_id(m, mjOBJ_ACTUATOR, p + "wrist_yaw");
    id.act_jaw_a = require_id(m, mjOBJ_ACTUATOR, p + "jaw_a");
    id.act_jaw_b = require_id(m, mjOBJ_ACTUATOR, p + "jaw_b");
    id.jaw_a_geom = require_id(m, mjOBJ_GEOM, p + "jaw_a");
    id.jaw_b_geom = require_id(m, mjOBJ_GEOM, p + "jaw_b");
    id.grip_site = require_id(m, mjOBJ_SITE, p + "grip");
    id.jaw_base_site = require_id(m, mjOBJ_SITE, p + "jaw_base");
  }
  piece_body_.clear();
  for (int k = 0; k < config_.objects.count; ++k) {
    piece_body_.push_back(require_id(m, mjOBJ_BODY, practice_mjcf::piece_body(k)));
  }
  const int sac = config_.tissue.enabled ? require_id(m, mjOBJ_BODY, practice_mjcf::kSacBody) : -1;
  tissue_body_.clear();
  for (int b = 1; b < m->nbody; ++b) {
    if (sac >= 0 && b != sac && under(m, b, sac)) tissue_body_.push_back(b);
  }
  if (sac >= 0 && tissue_body_.empty()) {
    throw std::runtime_error("practice scene: the sac composite made no element bodies");
  }
  if (sac >= 0) {
    // The composite gives its parent a centre sphere (radius 10 mm) with the elements' contact
    // bits: a rigid core as tall as the sac itself. Only the elements are the sac.
    const int core = require_id(m, mjOBJ_GEOM, std::string(practice_mjcf::kSacPrefix) + "Gcenter");
    m->geom_contype[core] = 0;
    m->geom_conaffinity[core] = 0;
    m->geom_rgba[4 * core + 3] = 0.0F;
  }
  geom_arm_.assign(static_cast<std::size_t>(m->ngeom), -1);
  geom_jaw_.assign(static_cast<std::size_t>(m->ngeom), 0);
  geom_piece_.assign(static_cast<std::size_t>(m->ngeom), -1);
  geom_tissue_.assign(static_cast<std::size_t>(m->ngeom), 0);
  for (int g = 0; g < m->ngeom; ++g) {
    const auto gi = static_cast<std::size_t>(g);
    const int b = m->geom_bodyid[g];
    for (int a = 0; a < kArms; ++a) {
      if (under(m, b, instrument_bodies[static_cast<std::size_t>(a)])) {
        geom_arm_[gi] = static_cast<signed char>(a);
      }
      if (g == ids_[static_cast<std::size_t>(a)].jaw_a_geom) geom_jaw_[gi] = 1;
      if (g == ids_[static_cast<std::size_t>(a)].jaw_b_geom) geom_jaw_[gi] = 2;
    }
    for (std::size_t k = 0; k < piece_body_.size(); ++k) {
      if (b == piece_body_[k]) geom_piece_[gi] = static_cast<int>(k);
    }
    if (sac >= 0 && b != sac && under(m, b, sac)) geom_tissue_[gi] = 1;
  }
  piece_jaw_touch_.assign(piece_body_.size(), {});
  tissue_rest_S_.assign(tissue_body_.size(), Vec3::Zero());
}

void PracticeWorld::reset(const mjModel* m, const mjData* d) {
  (void)m;
  cmd_ = {};
  last_ = {};
  for (std::size_t i = 0; i < tissue_body_.size(); ++i) {
    tissue_rest_S_[i] = vec(d->xpos + 3 * tissue_body_[i]);
  }
}

void PracticeWorld::apply(mjData* d) const noexcept {
  for (int a = 0; a < kArms; ++a) {
    const auto& id = ids_[static_cast<std::size_t>(a)];
    const auto& c = cmd_[static_cast<std::size_t>(a)];
    d->ctrl[id.act_pitch] = c.wrist_pitch_rad;
    d->ctrl[id.act_yaw] = c.wrist_yaw_rad;
    d->ctrl[id.act_jaw_a] = c.jaw_rad;
    d->ctrl[id.act_jaw_b] = c.jaw_rad;
  }
}

void PracticeWorld::capture(const mjModel* m, mjData* d) noexcept {
  last_ = {};
  for (auto& t : piece_jaw_touch_) t = {};
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    const auto g1 = static_cast<std::size_t>(con.geom1);
    const auto g2 = static_cast<std::size_t>(con.geom2);
    const int a1 = geom_arm_[g1];
    const int a2 = geom_arm_[g2];
    if (a1 < 0 && a2 < 0) continue;
    mjtNum f6[6];
    mj_contactForce(m, d, i, f6);
    const double fn = f6[0];
    if (a1 >= 0 && a2 >= 0) {
      if (a1 != a2) {
        last_[static_cast<std::size_t>(a1)].other_instrument = true;
        last_[static_cast<std::size_t>(a2)].other_instrument = true;
      }
      continue;
    }
    // One side is an instrument geom of arm a, the other something else.
    const bool first = a1 >= 0;
    const int a = first ? a1 : a2;
    const std::size_t gi = first ? g1 : g2;
    const std::size_t go = first ? g2 : g1;
    auto& arm = last_[static_cast<std::size_t>(a)];
    const int jaw = geom_jaw_[gi];
    if (geom_tissue_[go] != 0) {
      arm.tissue_n += fn;
      if (jaw != 0) arm.pinch_n += fn;
    }
    const int piece = geom_piece_[go];
    if (piece >= 0 && jaw != 0) {
      arm.pinch_n += fn;
      piece_jaw_touch_[static_cast<std::size_t>(piece)][static_cast<std::size_t>(2 * a + jaw - 1)] =
          1;
    }
  }
  for (std::size_t k = 0; k < piece_jaw_touch_.size(); ++k) {
    for (int a = 0; a < kArms; ++a) {
      const auto& t = piece_jaw_touch_[k];
      if (t[static_cast<std::size_t>(2 * a)] != 0 && t[static_cast<std::size_t>(2 * a + 1)] != 0) {
        last_[static_cast<std::size_t>(a)].held_piece = static_cast<int>(k);
      }
    }
  }
}

InstrumentTruth PracticeWorld::instrument(const mjData* d, int arm, const Pose& X_SF) const {
  const auto& id = ids_[static_cast<std::size_t>(arm)];
  const auto& c = last_[static_cast<std::size_t>(arm)];
  InstrumentTruth t;
  t.wrist_pitch_rad = d->qpos[id.wrist_pitch_q];
  t.wrist_yaw_rad = d->qpos[id.wrist_yaw_q];
  t.jaw_a_rad = d->qpos[id.jaw_a_q];
  t.jaw_b_rad = d->qpos[id.jaw_b_q];
  t.jaw_command_rad = cmd_[static_cast<std::size_t>(arm)].jaw_rad;
  t.grip_F = X_SF.inverse() * vec(d->site_xpos + 3 * id.grip_site);
  const mjtNum* R = d->site_xmat + 9 * id.jaw_base_site;  // row-major S ← yaw body
  const Eigen::Matrix3d R_FS = X_SF.linear().transpose();
  t.jaw_axis_F = R_FS * Vec3(R[2], R[5], R[8]);
  t.jaw_open_F = R_FS * Vec3(R[0], R[3], R[6]);
  t.pinch_force_n = c.pinch_n;
  t.tissue_force_n = c.tissue_n;
  t.held_piece = c.held_piece;
  t.touches_other_instrument = c.other_instrument;
  return t;
}

PieceTruth PracticeWorld::piece(const mjData* d, int k) const {
  const int b = piece_body_[static_cast<std::size_t>(k)];
  PieceTruth t;
  t.p_S = vec(d->xpos + 3 * b);
  t.q_S = Eigen::Quaterniond(d->xquat[4 * b], d->xquat[4 * b + 1], d->xquat[4 * b + 2],
                             d->xquat[4 * b + 3]);
  const auto& o = config_.objects;
  const double dx = t.p_S.x() - o.target_center_m[0];
  const double dy = t.p_S.y() - o.target_center_m[1];
  // Resting on the board: its centre no higher than a half-diagonal above the top.
  const double rest_max = o.board_center_m[2] + 1.8 * o.half_size_m;
  t.in_target = dx * dx + dy * dy <= o.target_radius_m * o.target_radius_m && t.p_S.z() < rest_max;
  return t;
}

TissueTruth PracticeWorld::tissue(const mjData* d) const {
  TissueTruth t;
  t.elements = static_cast<int>(tissue_body_.size());
  for (std::size_t i = 0; i < tissue_body_.size(); ++i) {
    const Vec3 dp = vec(d->xpos + 3 * tissue_body_[i]) - tissue_rest_S_[i];
    t.max_displacement_m = std::max(t.max_displacement_m, dp.norm());
    t.centroid_displacement_S += dp;
  }
  if (t.elements > 0) t.centroid_displacement_S /= static_cast<double>(t.elements);
  return t;
}

}  // namespace openmaster::sim
