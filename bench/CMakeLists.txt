# Google Benchmark programs (bench/<name>.cc) and the PyTorch peer comparison scripts.
file(GLOB FLOWCLAS_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(bench_source ${FLOWCLAS_BENCHES})
  get_filename_component(bench_name ${bench_source} NAME_WE)
  add_project_bench(${bench_name} DEPS flowclas_graph)
endforeach()

# The CPU's measured fp32 FMA peak (docs/performance.md's denominator).
add_executable(fma_peak fma_peak.cc)

# The PyTorch peer's training-step configuration, timed (plain gflags main; see compare_peer.py).
if(TARGET flowclas_train)
  add_executable(train_step_peer train_step_peer.cc)
  target_link_libraries(train_step_peer PRIVATE flowclas_train gflags)
endif()

# One flow layer's forward + backward, timed (plain gflags main; see compare_flow_layers.py).
add_executable(flow_layer_peer flow_layer_peer.cc)
target_link_libraries(flow_layer_peer PRIVATE flowclas_layers gflags)

# The native DINOv2 ViT forward, timed (plain gflags main; see compare_vit.py).
if(TARGET flowclas_encoders)
  add_executable(vit_forward vit_forward.cc)
  target_link_libraries(vit_forward PRIVATE flowclas_encoders gflags)
endif()

# Loads a COCO instances file and prints what it kept, the time and the peak RSS (the full-size
# check of data/coco_outlier_bank.h; scripts/make_coco_scale.py writes a train2017-sized file).
if(TARGET flowclas_data)
  add_executable(coco_scale_load coco_scale_load.cc)
  target_link_libraries(coco_scale_load PRIVATE flowclas_data)
endif()

# Allreduce bandwidth between mpirun's ranks (plain main; docs/distributed.md).
if(TARGET flowclas_train)
  add_executable(allreduce_bandwidth allreduce_bandwidth.cc)
  target_link_libraries(allreduce_bandwidth PRIVATE flowclas_train)
endif()

# The exported ONNX graph under OpenCV DNN against the native scorer: time and score difference
# (and the synthetic scene .ci/install_check.sh scores with the installed example).
if(TARGET flowclas_deploy)
  add_executable(onnx_vs_native onnx_vs_native.cc)
  target_link_libraries(onnx_vs_native PRIVATE flowclas_deploy flowclas_data gflags)
endif()

# An untrained, randomised checkpoint of a given shape, and the native scoring of one image's
# features timed: the native side of bench/compare_ort.py (bench/ort_peer.js is ONNX Runtime's).
if(TARGET flowclas_deploy)
  add_executable(random_checkpoint random_checkpoint.cc)
  target_link_libraries(random_checkpoint PRIVATE flowclas_model_io gflags)
  add_executable(score_peer score_peer.cc)
  target_link_libraries(score_peer PRIVATE flowclas_deploy gflags)
endif()

# An encoder's features per cell with majority labels, for bench/feature_ceiling.py (plain gflags
# main; docs/results.md, the ceiling of the built-in encoder's features).
if(TARGET flowclas_data)
  add_executable(cell_features cell_features.cc)
  target_link_libraries(cell_features PRIVATE flowclas_data gflags)
endif()
