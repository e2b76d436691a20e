// The CUDA network backend's memory: device buffers, its stream and cuBLAS handle, the per-net
// activation buffers (contexts) and the growing workspace.
#include <algorithm>

#include "nn_internal.cuh"

namespace dgcs::cuda {

void throw_cublas_error(int status, const char* expr, const char* file, int line) {
  const auto st = static_cast<cublasStatus_t>(status);
  throw Error(std::string("cuBLAS error ") + cublasGetStatusName(st) + " (" + cublasGetStatusString(st) + ") in `" + expr + "` (" +
              file + ":" + std::to_string(line) + ")");
}

bool stream_capturing(cudaStream_t s) {
  cudaStreamCaptureStatus st = cudaStreamCaptureStatusNone;
  DGCS_CUDA_CHECK(cudaStreamIsCapturing(s, &st));
  return st != cudaStreamCaptureStatusNone;
}

namespace {
constexpr std::size_t kBlasWorkspaceBytes = std::size_t(32) << 20;  // cuBLAS's own scratch (32 MiB: Hopper's recommendation)
}

cublasHandle_t CudaNnBackend::Impl::blas_on(cudaStream_t s) {
  if (s != blas_stream) {
    DGCS_CUBLAS_CHECK(cublasSetStream(blas, s));
    // cublasSetStream resets the workspace to cuBLAS's pool: set ours again (no allocation in capture).
    DGCS_CUBLAS_CHECK(cublasSetWorkspace(blas, blas_ws.data(), blas_ws.bytes()));
    blas_stream = s;
  }
  return blas;
}

CudaNnBackend::CudaNnBackend() : impl_(std::make_unique<Impl>()) {
  DGCS_CHECK(cuda_device_count() > 0, "CudaNnBackend: no CUDA device (or no driver)");
  DGCS_CUDA_CHECK(cudaGetDevice(&impl_->device));
  DGCS_CUDA_CHECK(cudaStreamCreateWithFlags(&impl_->stream, cudaStreamNonBlocking));
  DGCS_CUBLAS_CHECK(cublasCreate(&impl_->blas));
  // FP32: the default math mode uses no TF32 tensor-op math (CUBLAS_TF32_TENSOR_OP_MATH is not set).
  DGCS_CUBLAS_CHECK(cublasSetMathMode(impl_->blas, CUBLAS_DEFAULT_MATH));
  DGCS_CUBLAS_CHECK(cublasSetPointerMode(impl_->blas, CUBLAS_POINTER_MODE_HOST));
  impl_->blas_ws = DeviceBuffer<unsigned char>(kBlasWorkspaceBytes);
  impl_->blas_on(impl_->stream);
}

CudaNnBackend::~CudaNnBackend() {
  if (!impl_) return;
  if (impl_->stream) (void)cudaStreamSynchronize(impl_->stream);
  if (impl_->blas) (void)cublasDestroy(impl_->blas);
  impl_->blas_ws = DeviceBuffer<unsigned char>();
  impl_->row_scratch = DeviceBuffer<int>();
  if (impl_->stream) (void)cudaStreamDestroy(impl_->stream);
}

void* CudaNnBackend::stream_handle() const { return impl_->stream; }

void* CudaNnBackend::allocate(std::size_t bytes) {
  DGCS_CHECK(!stream_capturing(impl_->stream), "CudaNnBackend::allocate: not while the backend's stream is being captured");
  return device_malloc(bytes);
}
void CudaNnBackend::deallocate(void* p) noexcept { device_free(p); }

void CudaNnBackend::upload(void* dst, const void* host_src, std::size_t bytes, Stream s) {
  if (bytes == 0) return;
  // From pageable memory the call returns once the source is staged: the caller may free it.
  DGCS_CUDA_CHECK(cudaMemcpyAsync(dst, host_src, bytes, cudaMemcpyHostToDevice, impl_->resolve(s)));
}
void CudaNnBackend::download(void* host_dst, const void* src, std::size_t bytes, Stream s) {
  if (bytes == 0) return;
  const cudaStream_t st = impl_->resolve(s);
  DGCS_CUDA_CHECK(cudaMemcpyAsync(host_dst, src, bytes, cudaMemcpyDeviceToHost, st));
  DGCS_CUDA_CHECK(cudaStreamSynchronize(st));
}
void CudaNnBackend::copy(void* dst, const void* src, std::size_t bytes, Stream s) {
  if (bytes == 0 || dst == src) return;
  DGCS_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToDevice, impl_->resolve(s)));
}
void CudaNnBackend::zero(void* dst, std::size_t bytes, Stream s) {
  if (bytes == 0) return;
  DGCS_CUDA_CHECK(cudaMemsetAsync(dst, 0, bytes, impl_->resolve(s)));
}
void CudaNnBackend::synchronize(Stream s) { DGCS_CUDA_CHECK(cudaStreamSynchronize(impl_->resolve(s))); }

float* Scratch::get(std::size_t n, cudaStream_t s, const char* what) {
  if (n <= buf.size()) return buf.data();
  DGCS_CHECK(!stream_capturing(s), std::string(what) +
                                       ": the workspace would have to grow while the stream is being captured; run the same ops once "
                                       "uncaptured first (they size the workspace)");
  // The old buffer may still be read by queued work: cudaFree waits for the device.
  buf = DeviceBuffer<float>();
  buf = DeviceBuffer<float>(n);
  return buf.data();
}

NetBuffers::NetBuffers(const dnn::Net& n, int rows_, bool input_grad) : net(&n), max_rows(rows_) {
  shapes = dnn::net_shapes(n);
  param_offsets = dnn::layer_param_offsets(n);
  act.resize(shapes.size());
  grad.resize(shapes.size());
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    numel.push_back(dnn::numel(shapes[i]));
    const std::size_t sz = std::size_t(max_rows) * std::size_t(numel.back());
    act[i] = DeviceBuffer<float>(sz);
    if (i > 0 || input_grad) grad[i] = DeviceBuffer<float>(sz);
  }
}

CudaContext::CudaContext(const dnn::ConditionalNet& n, int batch) : dnn::NetContext(batch), net(&n) {
  feat_dim = int(dnn::feature_dim(n));
  // The encoder's buffers are made by the first forward, for its tau_rows (1 with a shared scene:
  // a million seeds of one scene need the encoder's activations once, not a million times).
  mlp = std::make_unique<NetBuffers>(n.mlp, batch, false);  // its input gradient goes to din
  din = DeviceBuffer<float>(std::size_t(batch) * std::size_t(n.side_dim + feat_dim));
  dfeat = DeviceBuffer<float>(std::size_t(batch) * std::size_t(feat_dim));
}

NetBuffers& ensure_net_buffers(std::unique_ptr<NetBuffers>& b, const dnn::Net& net, int rows, bool input_grad, cudaStream_t s,
                               const char* what) {
  if (!b || b->net != &net || b->max_rows < rows || b->shapes != dnn::net_shapes(net)) {
    DGCS_CHECK(!stream_capturing(s), std::string(what) + " buffers would have to be made (or grown to " + std::to_string(rows) +
                                         " rows) while the stream is being captured; run the same ops once uncaptured first");
    b.reset();
    b = std::make_unique<NetBuffers>(net, rows, input_grad);
  }
  return *b;
}

CudaContext& cuda_context(dnn::NetContext& ctx, const dnn::ConditionalNet& net, const char* op) {
  auto* c = dynamic_cast<CudaContext*>(&ctx);
  DGCS_CHECK(c != nullptr, std::string("CudaNnBackend::") + op + ": the context was not made by the CUDA backend");
  DGCS_CHECK(c->net == &net, std::string("CudaNnBackend::") + op + ": the context was made for another network");
  return *c;
}
CudaWorkspace& cuda_workspace(dnn::Workspace& ws, const char* op) {
  auto* w = dynamic_cast<CudaWorkspace*>(&ws);
  DGCS_CHECK(w != nullptr, std::string("CudaNnBackend::") + op + ": the workspace was not made by the CUDA backend");
  return *w;
}

std::unique_ptr<dnn::NetContext> CudaNnBackend::make_context(const dnn::ConditionalNet& net, int batch) {
  DGCS_CHECK(batch >= 1, "CudaNnBackend::make_context: batch must be >= 1");
  return std::make_unique<CudaContext>(net, batch);
}
std::unique_ptr<dnn::Workspace> CudaNnBackend::make_workspace() { return std::make_unique<CudaWorkspace>(); }

}  // namespace dgcs::cuda
