# dgcs_kernels: the CUDA backend (built only where a CUDA toolkit is found).
file(GLOB DGCS_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cu ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_kernels ${DGCS_KERNEL_SOURCES})
add_library(dgcs::kernels ALIAS dgcs_kernels)
target_include_directories(dgcs_kernels PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_kernels PUBLIC dgcs_core PRIVATE CUDA::cudart_static)
set_target_properties(dgcs_kernels PROPERTIES EXPORT_NAME kernels OUTPUT_NAME dgcs_kernels CUDA_SEPARABLE_COMPILATION OFF)
# The network backend (nn_*.cu): cuBLAS for the FP32 matrix products.
target_link_libraries(dgcs_kernels PRIVATE CUDA::cublas)
# The batched projector on the GPU (projection_batched*.cu, one file per task): batched_projector.h's template, the
# CPU's certification and the Ipopt pool for what it leaves (dgcs/projection/batched.h).
target_link_libraries(dgcs_kernels PUBLIC dgcs_projection)
target_link_libraries(dgcs_kernels PRIVATE ${CMAKE_DL_LIBS})  # nccl_group.cu loads libnccl at run time
