#include "rehab/model/mujoco_util.hpp"

#include "rehab/core/error.hpp"

namespace rehab::model {

MjModelPtr load_mjcf(const std::string& path) {
  char error[1024] = {0};
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (!m) throw ConfigError(path, "", std::string("MuJoCo cannot load the model: ") + error);
  return MjModelPtr(m);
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
    m->dof_armature[dof] = m->dof_armature[dof] * mass_scale + cfg.reflected_inertia[j];
  }
  m->opt.timestep = cfg.physics_timestep_s;
  // Derived constants (subtree masses, etc.) must follow the new inertias.
  MjDataPtr d(mj_makeData(m.get()));
  mj_setConst(m.get(), d.get());
  return m;
}

}  // namespace rehab::model
