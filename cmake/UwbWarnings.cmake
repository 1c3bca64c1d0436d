# uwb_warnings(target): the project's warning set; errors when UWB_WERROR is ON (CI).
function(uwb_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(UWB_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# Flags of the firmware-style build: what a microcontroller toolchain would accept.
# UWB_MCU_BUILD=1 also drops the host-only parts of core/common/status.h (owned messages, ToString).
set(UWB_MCU_FLAGS -fno-exceptions -fno-rtti -DUWB_MCU_BUILD=1 -DUWB_MAX_ANCHORS=64 -DUWB_SCALAR_FLOAT=1 -DEIGEN_NO_MALLOC -DEIGEN_NO_IO)
