#include "rehab/model/mujoco_util.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <sstream>
#include <vector>

#include "rehab/core/error.hpp"
#include "rehab/core/yaml.hpp"
#include "rehab/model/device_schema.hpp"

namespace rehab::model {
namespace {

// MuJoCo's default handlers print to stdout and append to MUJOCO_LOG.TXT in the working
// directory. Ours send warnings to stderr (or, while a model loads, collect them so the load
// fails with them) and turn a fatal error into an exception.
thread_local std::vector<std::string>* g_capture = nullptr;

void on_warning(const char* msg) {
  if (g_capture) {
    g_capture->push_back(msg);
    return;
  }
  std::cerr << "rehab: MuJoCo warning: " << msg << std::endl;
}

void on_error(const char* msg) {
  // mju_error must not return into MuJoCo; the exception unwinds to the caller of the MuJoCo
  // function (x86-64 C frames carry unwind tables). The CLI reports it and exits 1.
  throw RunFailure(std::string("MuJoCo error: ") + msg);
}

// A numeric token that is NaN or infinite (nan, inf, 1e999) anywhere in an attribute value.
// A plain scan, not std::regex: libstdc++'s regex recurses per character and would overflow the
// stack on a long attribute.
void refuse_non_finite_attributes(const std::string& xml, const std::string& path) {
  size_t pos = 0;
  while ((pos = xml.find('=', pos)) != std::string::npos) {
    size_t name_end = pos;
    while (name_end > 0 && std::isspace(static_cast<unsigned char>(xml[name_end - 1]))) --name_end;
    size_t name_begin = name_end;
    while (name_begin > 0 && (std::isalnum(static_cast<unsigned char>(xml[name_begin - 1])) ||
                              xml[name_begin - 1] == '_' || xml[name_begin - 1] == ':'))
      --name_begin;
    size_t v = pos + 1;
    while (v < xml.size() && std::isspace(static_cast<unsigned char>(xml[v]))) ++v;
    if (v >= xml.size() || (xml[v] != '"' && xml[v] != '\'')) {
      pos = v;
      continue;
    }
    const size_t close = xml.find(xml[v], v + 1);
    if (close == std::string::npos) break;  // MuJoCo's parser reports the broken XML
    const std::string value = xml.substr(v + 1, close - v - 1);
    const std::string name = xml.substr(name_begin, name_end - name_begin);
    // Attributes that hold names, not numbers (a joint may be called "inf").
    static const char* const kNameAttributes[] = {
        "name",    "class",     "childclass", "joint",         "joint1",   "joint2",
        "body",    "body1",     "body2",      "site",          "tendon",   "tendon1",
        "tendon2", "geom",      "geom1",      "geom2",         "material", "texture",
        "mesh",    "hfield",    "file",       "model",         "target",   "objname",
        "prefix",  "cranksite", "slidersite", "jointinparent", "type",     "objtype"};
    bool is_name = false;
    for (const char* a : kNameAttributes) is_name = is_name || name == a;
    if (is_name) {
      pos = close + 1;
      continue;
    }
    std::istringstream tokens(value);
    std::string tok;
    while (tokens >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() && *end == '\0' && !std::isfinite(d)) {
        const auto line = 1 + std::count(xml.begin(), xml.begin() + static_cast<long>(pos), '\n');
        throw ConfigError(path + ":" + std::to_string(line), "",
                          "attribute " + name + "=\"" + value.substr(0, 80) +
                              "\" holds a non-finite number ('" + tok.substr(0, 40) + "')");
      }
    }
    pos = close + 1;
  }
}

template <typename T>
bool all_finite(const T* v, long n) {
  for (long i = 0; i < n; ++i)
    if (!std::isfinite(static_cast<double>(v[i]))) return false;
  return true;
}

void refuse_non_finite_model(const mjModel* m, const std::string& path) {
  struct Field {
    const char* name;
    bool ok;
  };
  const Field fields[] = {
      {"body pos", all_finite(m->body_pos, 3L * m->nbody)},
      {"body quat", all_finite(m->body_quat, 4L * m->nbody)},
      {"body ipos", all_finite(m->body_ipos, 3L * m->nbody)},
      {"body iquat", all_finite(m->body_iquat, 4L * m->nbody)},
      {"body mass", all_finite(m->body_mass, m->nbody)},
      {"body inertia", all_finite(m->body_inertia, 3L * m->nbody)},
      {"joint pos", all_finite(m->jnt_pos, 3L * m->njnt)},
      {"joint axis", all_finite(m->jnt_axis, 3L * m->njnt)},
      {"joint range", all_finite(m->jnt_range, 2L * m->njnt)},
      {"joint stiffness", all_finite(m->jnt_stiffness, m->njnt)},
      {"dof armature", all_finite(m->dof_armature, m->nv)},
      {"dof damping", all_finite(m->dof_damping, m->nv)},
      {"dof frictionloss", all_finite(m->dof_frictionloss, m->nv)},
      {"geom size", all_finite(m->geom_size, 3L * m->ngeom)},
      {"geom pos", all_finite(m->geom_pos, 3L * m->ngeom)},
      {"geom rgba", all_finite(m->geom_rgba, 4L * m->ngeom)},
      {"site pos", all_finite(m->site_pos, 3L * m->nsite)},
      {"actuator gear", all_finite(m->actuator_gear, 6L * m->nu)},
      {"actuator ctrlrange", all_finite(m->actuator_ctrlrange, 2L * m->nu)},
      {"option gravity", all_finite(m->opt.gravity, 3)},
      {"option timestep", std::isfinite(m->opt.timestep)},
  };
  for (const auto& f : fields)
    if (!f.ok) throw ConfigError(path, "", std::string(f.name) + " holds a non-finite number");
}

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_warning = on_warning;
    mju_user_error = on_error;
  });
}

MjModelPtr load_mjcf(const std::string& path) {
  install_mujoco_handlers();
  const std::string xml = core::read_text_file(path, kMaxModelBytes);
  refuse_non_finite_attributes(xml, path);
  std::vector<std::string> warnings;
  g_capture = &warnings;
  char error[1024] = {0};
  mjModel* raw = nullptr;
  try {
    raw = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  } catch (const RunFailure& e) {
    g_capture = nullptr;
    throw ConfigError(path, "", std::string("MuJoCo cannot load the model: ") + e.what());
  }
  g_capture = nullptr;
  MjModelPtr m(raw);
  if (!m) throw ConfigError(path, "", std::string("MuJoCo cannot load the model: ") + error);
  if (error[0] != '\0') warnings.push_back(error);
  if (!warnings.empty()) throw ConfigError(path, "", "MuJoCo warns: " + warnings.front());
  refuse_non_finite_model(m.get(), path);
  return m;
}

MjModelPtr build_device_model(const DeviceConfig& cfg, double mass_scale) {
  MjModelPtr m = load_mjcf(cfg.model_path);
  for (int b = 1; b < m->nbody; ++b) {
    m->body_mass[b] *= mass_scale;
    for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] *= mass_scale;
  }
  for (int j = 0; j < cfg.dofs; ++j) {
    const int dof = m->jnt_dofadr[j];
    // MJCF armature stands for moving masses the serial chain cannot hold (see model.xml).
    // An elastic joint's rotor is a state of its own, beyond the spring (sim/simulated_robot).
    m->dof_armature[dof] =
        m->dof_armature[dof] * mass_scale + (cfg.elastic.present ? 0.0 : cfg.reflected_inertia[j]);
  }
  m->opt.timestep = cfg.physics_timestep_s;
  // Derived constants (subtree masses, etc.) must follow the new inertias.
  MjDataPtr d(mj_makeData(m.get()));
  mj_setConst(m.get(), d.get());
  return m;
}

}  // namespace rehab::model
