# Tests of flowclas_model_io: the released FlowCLAS checkpoints read natively, our checkpoints'
# model and the encoder it names, the run folder's layout.
foreach(t official_checkpoint_test checkpoint_test run_folder_test)
  add_project_test(${t} DEPS flowclas_model_io)
endforeach()
