/* program.S: the Protoswarm program (.psb bytes), linked into flash as section .program.
 * The build passes the file's directory with -I and its name as PS_PROGRAM_FILE. */
    .section .program, "a"
    .global ps_fw_program
    .global ps_fw_program_end
ps_fw_program:
    .incbin PS_PROGRAM_FILE
ps_fw_program_end:
