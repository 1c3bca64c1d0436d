# core/ota: the firmware image format (header, signature, payload hash) shared by the boards, uwbd's
# firmware repository and `uwbctl firmware`. See core/CMakeLists.txt.
uwb_core_sources(
  firmware_image.cpp
)

uwb_core_test(core_ota_test
  firmware_image_test.cpp
)
