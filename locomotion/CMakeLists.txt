ferroclimb_add_part(locomotion PUBLIC_DEPS ferroclimb::core PRIVATE_DEPS Ceres::ceres)
