# Fuzz targets: one file per reader of outside bytes, each defining LLVMFuzzerTestOneInput.
#
# Every target is built twice when FLOWCLAS_FUZZ is on, once otherwise:
#  - fuzz_<name>_replay (always): the target plus replay_main.cc, which feeds every file of
#    corpus/<name>/ to it. Registered with ctest as fuzz.<name> under the label `fuzz`, so the normal
#    (GCC) build and the sanitizer trees replay the committed corpora in seconds.
#  - fuzz_<name> (FLOWCLAS_FUZZ=ON, clang): the libFuzzer binary, e.g.
#      ./build-fuzz/tests/fuzz/fuzz_npy -max_total_time=600 -rss_limit_mb=2048 \
#          /tmp/npy_corpus tests/fuzz/corpus/npy
#
# fuzz_<name>_replay's main links nothing of libFuzzer; `ctest -L fuzz` runs them.
function(add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name}_replay ${name}_fuzz.cc replay_main.cc)
  target_link_libraries(fuzz_${name}_replay PRIVATE ${ARG_DEPS})
  use_precompiled_headers(fuzz_${name}_replay)
  add_test(NAME fuzz.${name}
           COMMAND fuzz_${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  if(FLOWCLAS_FUZZ)
    add_executable(fuzz_${name} ${name}_fuzz.cc)
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()

if(TARGET flowclas_data)
  add_fuzz_target(image DEPS flowclas_data)
  add_fuzz_target(label DEPS flowclas_data)
  add_fuzz_target(coco_mask DEPS flowclas_data)
  add_fuzz_target(coco_instances DEPS flowclas_data)
endif()
if(TARGET flowclas_encoders)
  add_fuzz_target(encoder_description DEPS flowclas_encoders)
endif()
if(TARGET flowclas_eval)
  add_fuzz_target(npy DEPS flowclas_eval)
endif()
add_fuzz_target(archive DEPS flowclas_graph)
add_fuzz_target(pth DEPS flowclas_graph)
add_fuzz_target(safetensors DEPS flowclas_graph)
add_fuzz_target(flow_spec DEPS flowclas_layers)
if(TARGET flowclas_model_io)
  add_fuzz_target(official_checkpoint DEPS flowclas_model_io)
  add_fuzz_target(architecture DEPS flowclas_model_io)
endif()
