# Closed-loop runs: the locomotion controller driving the simulated robot (sim), their record, report
# and plots. Above both sim and locomotion; used by `ferroclimb sim` and `ferroclimb bench mpc`.
ferroclimb_add_part(closed_loop
  PUBLIC_DEPS ferroclimb::core
  PRIVATE_DEPS ferroclimb::datasets ferroclimb::sim ferroclimb::locomotion opencv_core opencv_imgproc
  opencv_imgcodecs)
