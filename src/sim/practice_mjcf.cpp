// MJCF pieces of the practice scene (MuJoCo 2.2.2 dialect; follower.md §5.5, §5.6).
#include "sim/practice_mjcf.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "sim/mjcf_text.hpp"

namespace openmaster::sim::practice_mjcf {
namespace {

using mjcf::num;
using mjcf::nums;

void require(bool ok, const std::string& key, const std::string& expected, double got) {
  if (!ok) {
    throw std::runtime_error("follower scene config: practice." + key + ": expected " + expected +
                             ", got " + num(got));
  }
}

// A hinge with its servo's passive side (damping, reflected inertia) and limits.
std::string hinge(const std::string& name, const char* axis, double lo, double hi, double damping,
                  double armature) {
  return "<joint name=\"" + name + "\" type=\"hinge\" axis=\"" + axis +
         "\" limited=\"true\" range=\"" + num(lo) + " " + num(hi) + "\" damping=\"" + num(damping) +
         "\" armature=\"" + num(armature) + "\"/>\n";
}

}  // namespace

void validate(const PracticeConfig& c, double shaft_radius_m, double table_top_m) {
  const auto& i = c.instrument;
  require(i.wrist_link_m > shaft_radius_m && i.wrist_link_m < 0.05, "instrument.wrist_link_m",
          "in (shaft radius, 0.05) m", i.wrist_link_m);
  require(i.wrist_pitch_max_rad > 0.0 && i.wrist_pitch_max_rad <= 1.6,
          "instrument.wrist_pitch_max_rad", "in (0, 1.6] rad", i.wrist_pitch_max_rad);
  require(i.wrist_yaw_max_rad > 0.0 && i.wrist_yaw_max_rad <= 1.6, "instrument.wrist_yaw_max_rad",
          "in (0, 1.6] rad", i.wrist_yaw_max_rad);
  require(i.jaw_length_m > 0.005 && i.jaw_length_m < 0.05, "instrument.jaw_length_m",
          "in (0.005, 0.05) m", i.jaw_length_m);
  require(i.jaw_half_width_m > 0.0 && i.jaw_half_thickness_m > 0.0, "instrument.jaw_half_*",
          "> 0 m", std::min(i.jaw_half_width_m, i.jaw_half_thickness_m));
  require(i.jaw_open_max_rad > 0.0 && i.jaw_open_max_rad < 1.2, "instrument.jaw_open_max_rad",
          "in (0, 1.2) rad", i.jaw_open_max_rad);
  require(i.jaw_close_min_rad < 0.0 && i.jaw_close_min_rad > -0.6, "instrument.jaw_close_min_rad",
          "in (-0.6, 0) rad", i.jaw_close_min_rad);
  require(i.jaw_mass_kg > 0.0, "instrument.jaw_mass_kg", "> 0 kg", i.jaw_mass_kg);
  for (const double v : {i.wrist_kp_nm_per_rad, i.wrist_tau_max_nm, i.wrist_armature,
                         i.jaw_kp_nm_per_rad, i.jaw_tau_max_nm, i.jaw_armature}) {
    require(v > 0.0, "instrument drive (kp, tau_max, armature)", "> 0", v);
  }
  require(i.wrist_damping_nms >= 0.0 && i.jaw_damping_nms >= 0.0, "instrument.*_damping_nms",
          ">= 0", std::min(i.wrist_damping_nms, i.jaw_damping_nms));
  require(i.jaw_friction > 0.0, "instrument.jaw_friction", "> 0", i.jaw_friction);
  const auto& o = c.objects;
  require(o.count >= 0 && o.count <= 8, "objects.count", "in [0, 8]", o.count);
  require(o.half_size_m > 0.001 && o.half_size_m < 0.02, "objects.half_size_m",
          "in (0.001, 0.02) m", o.half_size_m);
  require(o.mass_kg > 0.0, "objects.mass_kg", "> 0 kg", o.mass_kg);
  require(o.friction > 0.0, "objects.friction", "> 0", o.friction);
  require(o.board_half_size_m[0] > 0.0 && o.board_half_size_m[1] > 0.0, "objects.board_half_size_m",
          "> 0 m", std::min(o.board_half_size_m[0], o.board_half_size_m[1]));
  require(o.target_radius_m > 0.0, "objects.target_radius_m", "> 0 m", o.target_radius_m);
  require(o.board_center_m[2] > table_top_m + 0.005, "objects.board_center_m[2]",
          "5 mm or more above the table top (" + num(table_top_m) + " m)", o.board_center_m[2]);
  const auto& t = c.tissue;
  for (int k = 0; k < 3; ++k) {
    require(t.count[k] >= 3 && t.count[k] <= 8, "tissue.count", "in [3, 8] per axis", t.count[k]);
    require(t.bed_radii_m[k] > 0.0, "tissue.bed_radii_m", "> 0 m", t.bed_radii_m[k]);
  }
  require(t.spacing_m > 0.002 && t.spacing_m < 0.05, "tissue.spacing_m", "in (0.002, 0.05) m",
          t.spacing_m);
  // A shaft slips between the elements unless they overlap (follower.md §5.6).
  require(t.element_radius_m >= 0.5 * t.spacing_m && t.element_radius_m < t.spacing_m,
          "tissue.element_radius_m", "in [spacing/2, spacing) m", t.element_radius_m);
  require(t.element_mass_kg > 0.0, "tissue.element_mass_kg", "> 0 kg", t.element_mass_kg);
  require(t.stiffness_n_per_m > 0.0, "tissue.stiffness_n_per_m", "> 0 N/m", t.stiffness_n_per_m);
  require(t.damping_ns_per_m >= 0.0, "tissue.damping_ns_per_m", ">= 0", t.damping_ns_per_m);
  require(t.smooth_timeconst_s > 0.002, "tissue.smooth_timeconst_s", "> 0.002 s (2 steps)",
          t.smooth_timeconst_s);
  require(t.fix_timeconst_s > 0.002, "tissue.fix_timeconst_s", "> 0.002 s (2 steps)",
          t.fix_timeconst_s);
  require(t.friction >= 0.0, "tissue.friction", ">= 0", t.friction);
  require(t.force_threshold_n > 0.0, "tissue.force_threshold_n", "> 0 N", t.force_threshold_n);
}

std::string distal(const PracticeConfig& c, const std::string& p, double shaft_length_m,
                   double shaft_radius_m) {
  const auto& i = c.instrument;
  const double r = shaft_radius_m;
  const double wl = i.wrist_link_m;
  // Blade: a box from 2 mm past the yaw axis (the clevis) to jaw_length_m; its inner face on the
  // jaw plane x = 0 when the jaw's angle is 0.
  const double z0 = 0.002;
  const double hz = 0.5 * (i.jaw_length_m - z0);
  const double zc = z0 + hz;
  const double hx = i.jaw_half_thickness_m;
  const double jaw_i = i.jaw_mass_kg * (4.0 * hz * hz) / 3.0;  // rod about its end
  const auto blade = [&](const char* side, double sign) {
    std::ostringstream b;
    b << "<body name=\"" << p << "jaw_" << side << "\">\n"
      << "<inertial pos=\"" << num(sign * hx) << " 0 " << num(zc) << "\" mass=\""
      << num(i.jaw_mass_kg) << "\" diaginertia=\"" << num(jaw_i) << " " << num(jaw_i) << " "
      << num(0.1 * jaw_i) << "\"/>\n"
      << hinge(p + "jaw_" + side, sign > 0 ? "0 1 0" : "0 -1 0", i.jaw_close_min_rad,
               i.jaw_open_max_rad, i.jaw_damping_nms, i.jaw_armature)
      << "<geom name=\"" << p << "jaw_" << side << "\" type=\"box\" pos=\"" << num(sign * hx)
      << " 0 " << num(zc) << "\" size=\"" << num(hx) << " " << num(i.jaw_half_width_m) << " "
      << num(hz) << "\" rgba=\"0.75 0.75 0.7 1\"/>\n"
      << "<site name=\"" << p << "jaw_" << side << "_tip\" pos=\"" << num(sign * hx) << " 0 "
      << num(i.jaw_length_m) << "\" size=\"0.001\"/>\n"
      << "</body>\n";
    return b.str();
  };
  std::ostringstream x;
  x << "<body name=\"" << p << "wrist_pitch\" pos=\"0 0 " << num(shaft_length_m) << "\">\n"
    << "<inertial pos=\"0 0 " << num(0.5 * wl) << "\" mass=\"0.003\" diaginertia=\"1e-7 1e-7 "
    << "1e-8\"/>\n"
    << hinge(p + "wrist_pitch", "1 0 0", -i.wrist_pitch_max_rad, i.wrist_pitch_max_rad,
             i.wrist_damping_nms, i.wrist_armature)
    << "<geom name=\"" << p << "wrist_link\" type=\"capsule\" fromto=\"0 0 " << num(r) << " 0 0 "
    << num(wl - r - 0.001) << "\" size=\"" << num(r) << "\" rgba=\"0.3 0.3 0.32 1\"/>\n"
    << "<body name=\"" << p << "wrist_yaw\" pos=\"0 0 " << num(wl) << "\">\n"
    << "<inertial pos=\"0 0 0\" mass=\"0.001\" diaginertia=\"1e-8 1e-8 1e-8\"/>\n"
    << hinge(p + "wrist_yaw", "0 1 0", -i.wrist_yaw_max_rad, i.wrist_yaw_max_rad,
             i.wrist_damping_nms, i.wrist_armature)
    << "<site name=\"" << p << "jaw_base\" pos=\"0 0 0\" size=\"0.0015\"/>\n"
    << "<site name=\"" << p << "grip\" pos=\"0 0 " << num(0.6 * i.jaw_length_m)
    << "\" size=\"0.001\"/>\n"
    << blade("a", +1.0) << blade("b", -1.0) << "</body>\n</body>\n";
  return x.str();
}

std::string world(const PracticeConfig& c, double table_top_m) {
  std::ostringstream x;
  const auto& o = c.objects;
  const double top = o.board_center_m[2];
  const double h = 0.5 * (top - table_top_m);  // the board stands on the table
  x << "<geom name=\"board\" type=\"box\" pos=\"" << num(o.board_center_m[0]) << " "
    << num(o.board_center_m[1]) << " " << num(top - h) << "\" size=\""
    << num(o.board_half_size_m[0]) << " " << num(o.board_half_size_m[1]) << " " << num(h)
    << "\" rgba=\"0.85 0.85 0.8 1\"/>\n"
    << "<geom name=\"target_zone\" type=\"cylinder\" pos=\"" << num(o.target_center_m[0]) << " "
    << num(o.target_center_m[1]) << " " << num(top + 0.0002) << "\" size=\""
    << num(o.target_radius_m) << " 0.0002\" rgba=\"0.2 0.7 0.3 0.8\"/>\n";
  for (int k = 0; k < o.count; ++k) {
    const double px = o.first_position_m[0] + k * o.spacing_m[0];
    const double py = o.first_position_m[1] + k * o.spacing_m[1];
    const double s = o.half_size_m;
    const double inertia = o.mass_kg * (2.0 * s) * (2.0 * s) / 6.0;
    x << "<body name=\"" << piece_body(k) << "\" pos=\"" << num(px) << " " << num(py) << " "
      << num(top + s) << "\">\n"
      << "<freejoint name=\"" << piece_body(k) << "\"/>\n"
      << "<inertial pos=\"0 0 0\" mass=\"" << num(o.mass_kg) << "\" diaginertia=\"" << num(inertia)
      << " " << num(inertia) << " " << num(inertia) << "\"/>\n"
      << "<geom name=\"" << piece_body(k) << "\" type=\"box\" size=\"" << num(s) << " " << num(s)
      << " " << num(s) << "\" rgba=\"0.95 0.6 0.1 1\"/>\n"
      << "</body>\n";
  }
  const auto& t = c.tissue;
  x << "<geom name=\"liver_bed\" type=\"ellipsoid\" pos=\"" << nums(t.bed_center_m) << "\" size=\""
    << nums(t.bed_radii_m) << "\" rgba=\"0.55 0.2 0.2 1\"/>\n";
  if (t.enabled) {
    x << "<body name=\"" << kSacBody << "\" pos=\"" << nums(t.sac_center_m) << "\">\n"
      << "<composite type=\"ellipsoid\" prefix=\"" << kSacPrefix << "\" count=\"" << t.count[0]
      << " " << t.count[1] << " " << t.count[2] << "\" spacing=\"" << num(t.spacing_m)
      << "\" solrefsmooth=\"" << num(t.smooth_timeconst_s) << " 1\">\n"
      << "<geom type=\"sphere\" size=\"" << num(t.element_radius_m) << "\" mass=\""
      << num(t.element_mass_kg) << "\" rgba=\"0.45 0.6 0.25 1\"/>\n"
      << "<joint kind=\"main\" stiffness=\"" << num(t.stiffness_n_per_m) << "\" damping=\""
      << num(t.damping_ns_per_m) << "\" solreffix=\"" << num(t.fix_timeconst_s) << " 1\"/>\n"
      << "</composite>\n</body>\n";
  }
  return x.str();
}

std::vector<std::string> tissue_geoms(const PracticeConfig& c) {
  std::vector<std::string> g;
  const auto& t = c.tissue;
  if (!t.enabled) return g;
  // The ellipsoid composite makes only the grid's surface elements, named prefix + G + i_j_k.
  for (int i = 0; i < t.count[0]; ++i) {
    for (int j = 0; j < t.count[1]; ++j) {
      for (int k = 0; k < t.count[2]; ++k) {
        const bool surface = i == 0 || j == 0 || k == 0 || i == t.count[0] - 1 ||
                             j == t.count[1] - 1 || k == t.count[2] - 1;
        if (surface) {
          g.push_back(std::string(kSacPrefix) + "G" + std::to_string(i) + "_" + std::to_string(j) +
                      "_" + std::to_string(k));
        }
      }
    }
  }
  return g;
}

std::string contacts(const PracticeConfig& c) {
  std::ostringstream x;
  const auto pair = [&](const std::string& g1, const std::string& g2, int condim, double mu,
                        const char* solref) {
    x << "<pair geom1=\"" << g1 << "\" geom2=\"" << g2 << "\" condim=\"" << condim
      << "\" friction=\"" << num(mu) << " " << num(mu) << " 0.005 0.0001 0.0001\" solref=\""
      << solref << "\" solimp=\"0.95 0.99 0.001 0.5 2\"/>\n";
  };
  // Stiff contacts (solref at two timesteps): the default 20 ms let a jaw sink 2.5 mm into a
  // piece at a fraction of its pinch. With the option's elliptic cone and noslip iterations
  // (follower_scene.cpp) a held piece slips < 0.1 mm over a 2-s carry. Friction: the larger of
  // the two surfaces' (as MuJoCo mixes it); the blades' faces and the pieces grip with condim 4
  // (torsional friction too), everything else with condim 3.
  const char* stiff = "0.002 1";
  const char* soft = "0.003 1";  // on tissue (the elements are light; a stiffer one jitters)
  const double mu_jaw = c.instrument.jaw_friction;
  const double mu_piece = c.objects.friction;
  const double mu_tissue = c.tissue.friction;
  const std::vector<std::string> tissue = tissue_geoms(c);
  for (const char* p : {"r_", "l_"}) {
    const std::string inst[4] = {std::string(p) + "shaft", std::string(p) + "wrist_link",
                                 std::string(p) + "jaw_a", std::string(p) + "jaw_b"};
    for (int g = 0; g < 4; ++g) {
      const bool blade = g >= 2;
      const double mu = blade ? mu_jaw : 1.0;
      for (const char* s : {"board", "liver_bed"}) pair(s, inst[g], 3, mu, stiff);
      if (g > 0) pair("table", inst[g], 3, mu, stiff);  // the shaft's pair is the bench scene's
      for (int k = 0; k < c.objects.count; ++k) {
        pair(piece_body(k), inst[g], blade ? 4 : 3, std::max(mu, mu_piece), stiff);
      }
      for (const auto& e : tissue) {
        pair(e, inst[g], mu_tissue > 0.0 ? 3 : 1, mu_tissue > 0.0 ? mu_tissue : 1.0, soft);
      }
    }
  }
  // Instrument against instrument (the shafts' pair is the bench scene's).
  for (const char* a : {"shaft", "wrist_link", "jaw_a", "jaw_b"}) {
    for (const char* b : {"shaft", "wrist_link", "jaw_a", "jaw_b"}) {
      if (std::string(a) == "shaft" && std::string(b) == "shaft") continue;
      pair(std::string("r_") + a, std::string("l_") + b, 3, 1.0, stiff);
    }
  }
  for (int k = 0; k < c.objects.count; ++k) {
    pair("board", piece_body(k), 4, mu_piece, stiff);
    pair("table", piece_body(k), 3, mu_piece, stiff);
    for (int l = k + 1; l < c.objects.count; ++l) {
      pair(piece_body(k), piece_body(l), 4, mu_piece, stiff);
    }
  }
  return x.str();
}

std::string actuators(const PracticeConfig& c, const std::string& p) {
  const auto& i = c.instrument;
  std::string x;
  const auto servo = [&](const std::string& joint, double kp, double tmax) {
    x += "<general name=\"" + p + joint + "\" joint=\"" + p + joint +
         "\" gaintype=\"fixed\" gainprm=\"" + num(kp) + "\" biastype=\"affine\" biasprm=\"0 " +
         num(-kp) + " 0\" ctrllimited=\"false\" forcelimited=\"true\" forcerange=\"" + num(-tmax) +
         " " + num(tmax) + "\"/>\n";
  };
  servo("wrist_pitch", i.wrist_kp_nm_per_rad, i.wrist_tau_max_nm);
  servo("wrist_yaw", i.wrist_kp_nm_per_rad, i.wrist_tau_max_nm);
  servo("jaw_a", i.jaw_kp_nm_per_rad, i.jaw_tau_max_nm);
  servo("jaw_b", i.jaw_kp_nm_per_rad, i.jaw_tau_max_nm);
  return x;
}

}  // namespace openmaster::sim::practice_mjcf
