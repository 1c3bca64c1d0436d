# core/protocol: device-protocol framing (header, sealing, replay window, sealer/opener).
# See core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
uwb_core_sources(
  protocol_init.cpp
  frame_header.cpp
  session_keys.cpp
  frame_seal.cpp
  replay_window.cpp
  frame_codec.cpp
  handshake.cpp
)

uwb_core_test(core_protocol_test
  frame_header_test.cpp
  session_keys_test.cpp
  frame_seal_test.cpp
  replay_window_test.cpp
  frame_codec_test.cpp
  handshake_test.cpp
)
