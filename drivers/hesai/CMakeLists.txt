# Hesai PandarXT32 / XT16 / Pandar64 / 40P / QT64 decoder and PandarXT32 packet encoder.
liod_add_library(liod_drivers_hesai
  SOURCES
    model.cpp           # packet layouts, model names, built-in tables, calibration, point timing
    correction.cpp      # angle / firetime correction CSV parsers
    decoder.cpp         # data packets -> points
    scan_assembler.cpp  # packets -> sweeps (per-channel cut), stream counters
    encoder.cpp         # PandarXT32 packet encoder
  DEPS liod_types)
