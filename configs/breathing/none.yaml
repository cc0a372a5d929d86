# Every valid frame trains the INR (no breathing compensation).
mode: none
