"""Reading what runs produced: playing and scoring episodes, reading curve files, drawing figures."""
