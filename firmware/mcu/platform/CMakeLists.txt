# firmware/mcu/platform: the bare-metal platform of the MCU images (startup, vector table, linker
# script, semihosting, cycle counter, heap guard), and uwb_mcu_image() that links an image with it.
add_library(uwb_mcu_platform OBJECT startup.cpp semihost.cpp cycle_counter.cpp heap_guard.cpp)
uwb_warnings(uwb_mcu_platform)

set(UWB_MCU_PLATFORM_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")
set(UWB_MCU_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/link.ld CACHE INTERNAL "")
# Allocation entry points: wrapped and never defined, so reaching one is a link error (heap_guard.cpp).
set(UWB_MCU_NO_HEAP_WRAPS malloc calloc realloc free sbrk _Znwj _Znaj _ZnwjRKSt9nothrow_t _ZnajRKSt9nothrow_t
    _ZnwjSt11align_val_t _ZnajSt11align_val_t aligned_alloc memalign posix_memalign CACHE INTERNAL "")

# uwb_mcu_image(<name> [HEAP_TRAP] SOURCES a.cpp ... LIBS lib ...): <name>.elf, <name>.map beside it.
# Without HEAP_TRAP, code that can reach an allocation does not link. HEAP_TRAP (images whose code
# references Eigen's heap branch, e.g. through SelfAdjointEigenSolver): the wrapped entry points
# exist and end the run as a failure when called (heap_trap.cpp), so no allocation goes unnoticed.
function(uwb_mcu_image name)
  cmake_parse_arguments(I "HEAP_TRAP" "" "SOURCES;LIBS" ${ARGN})
  set(_extra "")
  if(I_HEAP_TRAP)
    set(_extra ${UWB_MCU_PLATFORM_DIR}/heap_trap.cpp)
  endif()
  add_executable(${name} ${I_SOURCES} ${_extra} $<TARGET_OBJECTS:uwb_mcu_platform>)
  set_target_properties(${name} PROPERTIES SUFFIX .elf)
  target_link_libraries(${name} PRIVATE ${I_LIBS})
  set(_wraps "")
  foreach(w ${UWB_MCU_NO_HEAP_WRAPS})
    list(APPEND _wraps -Wl,--wrap=${w})
  endforeach()
  target_link_options(${name} PRIVATE -nostartfiles -T${UWB_MCU_LINKER_SCRIPT}
    -Wl,--gc-sections -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map -Wl,--cref -Wl,--print-memory-usage
    ${_wraps})
  set_target_properties(${name} PROPERTIES LINK_DEPENDS ${UWB_MCU_LINKER_SCRIPT})
  uwb_warnings(${name})
endfunction()
