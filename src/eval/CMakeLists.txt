# liod_eval
