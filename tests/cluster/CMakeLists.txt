# cluster/mpirun_test: `mpirun -n 2|3 igev_mvs depth` and `mpirun -n 2 igev_mvs fuse` against one
# process, and a rank killed with SIGKILL followed by a rerun (tests/cluster/mpirun_test.sh).
if(TESTS_ENABLED AND IGEV_WITH_MPI AND TARGET igev_mvs AND TARGET igev_synth AND TARGET igev_resume_check)
  add_test(NAME cluster/mpirun_test
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpirun_test.sh ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:igev_synth>
            $<TARGET_FILE:igev_mvs> $<TARGET_FILE:igev_resume_check>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(cluster/mpirun_test PROPERTIES LABELS "data;mpi" SKIP_RETURN_CODE 77 TIMEOUT 900
    ENVIRONMENT "IGEV_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
