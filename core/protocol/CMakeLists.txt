# The wire protocol, portable (host and Cortex-M4F): framing, messages, streaming decoder.
target_sources(motorlab_core PRIVATE
  frame.cpp
  layout.cpp
  messages.cpp
  stream_decoder.cpp
)
