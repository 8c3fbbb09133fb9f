# flowclas_optim: AdamW with parameter groups, the one-cycle learning-rate schedule, clipping.
add_project_library(flowclas_optim SOURCES adamw.cc schedule.cc clip.cc DEPS flowclas_graph)
