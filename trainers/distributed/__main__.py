from trainers.distributed.cli import main

main()
