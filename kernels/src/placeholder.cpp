int dgcs_kernels_placeholder() { return 0; }
