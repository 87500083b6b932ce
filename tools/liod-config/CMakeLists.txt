liod_add_tool(liod-config SOURCES main.cpp DEPS liod_config liod_setup COMPONENT daemon)
