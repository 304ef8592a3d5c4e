# igev_core: LibTorch layers shared by IGEV-Stereo and IGEV-MVS, and the strict state_dict loader.
