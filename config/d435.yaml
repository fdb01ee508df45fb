# Depth camera model of an Intel RealSense D435 depth stream at its recommended resolution, for the simulated camera.
# (P) = published by Intel / the Magnecko paper (docs/ROBOT.md), (A) = assumption, meant to be tuned against real data.
format: 1
name: d435

width: 848                        # (P) recommended depth resolution
height: 480
hfov_deg: 87                      # (P) ~87° × 58°; fx = (width/2) / tan(hfov/2), fy likewise from vfov
vfov_deg: 58
min_range_m: 0.17                 # (P) minimum depth at 848×480; closer surfaces give no return
max_range_m: 6.0                  # (A) returns beyond this depth are dropped
depth_scale: 0.001                # (P) metres per 16-bit unit, as in RealSense depth PNGs
frame_rate_hz: 30                 # (P) depth stream rate; timestamps of generated sequences

stereo:
  baseline_m: 0.05                # (P) 50 mm
  disparity_sigma_px: 0.08        # (P) subpixel disparity noise: depth RMS = Z² · σ / (f · B)
  quantise: true                  # round depth to depth_scale, as the 16-bit depth stream does

dropouts:
  # Stereo matching fails where one camera sees what the other cannot (occlusion) and at object silhouettes: a
  # pixel whose 4-neighbour's depth differs by more than this fraction of its own depth drops out with this
  # probability.
  edge_relative_threshold: 0.05   # (A)
  edge_probability: 0.6           # (A)
  # Texture is foreshortened at grazing incidence (angle between the ray and the surface normal): no dropouts below
  # grazing_start_deg, rising linearly to every pixel dropped at grazing_full_deg.
  grazing_start_deg: 70           # (A)
  grazing_full_deg: 80            # (A)

# Extra depth noise (RMS along the surface normal, m) on condition patches: rust, dirt and cracks roughen the
# surface, so perception sees lower quality there.
roughness_m:                      # (A)
  rust: 0.002
  paint: 0.0003
  dirt: 0.0015
  crack: 0.003
  weld_seam: 0.0015
