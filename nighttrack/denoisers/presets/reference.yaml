# Parameters of the classical reference denoisers (OpenCV), per name. Options passed to
# build_denoiser override these.
nlm:
  # cv2.fastNlMeansDenoisingColored: filter strength for luminance (h) and colour (h_color),
  # template and search window sizes in pixels (odd).
  h: 10.0
  h_color: 10.0
  template_window: 7
  search_window: 21
bilateral:
  # cv2.bilateralFilter: neighbourhood diameter (pixels), colour sigma (0-255 levels), space sigma (pixels).
  diameter: 7
  sigma_color: 40.0
  sigma_space: 5.0
