# liod_dataset
