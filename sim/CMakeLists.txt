# MuJoCo world, simulated depth camera and the dataset generator.
ferroclimb_add_part(sim
  PUBLIC_DEPS ferroclimb::core ferroclimb::datasets ferroclimb::drivers
  PRIVATE_DEPS mujoco::mujoco yaml-cpp)
