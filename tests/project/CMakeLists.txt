# Tests of the project as a whole: the dependency rule between the folders, read from the sources.
add_project_test(dependency_rule_test)
target_compile_definitions(dependency_rule_test PRIVATE FLOWCLAS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
