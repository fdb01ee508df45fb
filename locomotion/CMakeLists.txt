ferroclimb_add_part(locomotion PUBLIC_DEPS ferroclimb::core ferroclimb::drivers PRIVATE_DEPS Ceres::ceres)
